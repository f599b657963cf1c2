// Animation players (matplotlib's jshtml) load their frames as they near the viewport.
// An embedded player carries every frame as a base64 image inside the page: 0.2-0.3 MB
// each, downloaded before the reader has scrolled to it. book/_ext/lean_pages.py moves the
// frames of each player into a file of its own, _static/anim/<digest>.js, and replaces the
// player's "new Animation(frames, ...)" with flLazyAnimation(img_id, url, build): the file
// is fetched when the player comes within 600 px of the viewport, or when a control of it
// takes focus, and then the player is built as matplotlib builds it. Until then a click on
// its controls only starts the load (its handlers name a player that does not exist yet).
(function () {
  "use strict";
  const players = new Map();  // img id -> {url, build, player, promise}
  let observer = null;

  function load(imgId) {
    const p = players.get(imgId);
    if (!p) return Promise.resolve();
    if (p.promise) return p.promise;
    p.promise = new Promise((resolve, reject) => {
      const script = document.createElement("script");
      script.src = p.url;
      script.onload = () => {
        const frames = (window.flAnimFrames || {})[imgId];
        if (!frames) { reject(new Error("no frames in " + p.url)); return; }
        p.build(frames);
        p.player.removeAttribute("aria-busy");
        p.player.dataset.flAnimReady = "true";
        resolve();
      };
      script.onerror = () => reject(new Error("animation frames did not load: " + p.url));
      document.head.append(script);
    });
    return p.promise;
  }

  window.flLazyAnimation = function (imgId, url, build) {
    const img = document.getElementById(imgId);
    const player = (img && img.closest(".animation")) || document.body;
    players.set(imgId, { url, build, player, promise: null });
    player.setAttribute("aria-busy", "true");
    const early = (e) => {
      if (player.dataset.flAnimReady) return;
      e.stopPropagation();
      e.preventDefault();
      load(imgId);
    };
    player.addEventListener("click", early, true);
    player.addEventListener("input", early, true);
    player.addEventListener("focusin", () => load(imgId), { once: true });
    if (!("IntersectionObserver" in window) || player === document.body) {
      load(imgId);
      return;
    }
    observer = observer || new IntersectionObserver((entries) => {
      for (const entry of entries) {
        if (!entry.isIntersecting) continue;
        observer.unobserve(entry.target);
        load(entry.target.dataset.flAnimImg);
      }
    }, { rootMargin: "600px 0px" });
    player.dataset.flAnimImg = imgId;
    observer.observe(player);
  };

  // Every player now (printing, tests): resolves once all are built.
  window.flLoadAllAnimations = () => Promise.all([...players.keys()].map(load));
})();
