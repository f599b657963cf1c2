// Keyboard access to the boxes that scroll, and the animation players in reduced motion.
// Loaded on every page by book/_ext/a11y_book.py; tests/browser/test_a11y.py scans the result.
//
// A wide table, code block, output or equation scrolls inside its own box (fl-layout.css),
// and a reader who cannot use a mouse must be able to focus that box to scroll it with the
// arrow keys (WCAG 2.1.1). Whether a box scrolls depends on the width of the window and on
// what scripts drew into it (MathJax, the live panels), so it is decided here, in the
// browser, and again whenever the page changes size or content.
(() => {
  "use strict";
  const BOXES = [
    ".bd-article pre", ".bd-article div.highlight", ".bd-article table",
    ".bd-article div.math", ".bd-article .math-wrapper", ".bd-article mjx-container",
    ".bd-article .cell_output", ".bd-article .output", ".bd-article .widget-subarea",
    ".bd-article .jupyter-widgets", ".bd-article .output_html", ".bd-article .text_html",
    ".bd-article .pst-scrollable-table-container", ".bd-article .table-wrapper",
    ".bd-article .genindextable", ".bd-article .animation", ".bd-article figure",
    ".bd-article .fl-live-table",
    ".bd-sidebar-primary .sidebar-primary-items__middle", ".bd-toc-nav",
  ].join(", ");

  const scrolls = (el) => {
    const cs = getComputedStyle(el);
    const x = /(auto|scroll)/.test(cs.overflowX) && el.scrollWidth > el.clientWidth + 1;
    const y = /(auto|scroll)/.test(cs.overflowY) && el.scrollHeight > el.clientHeight + 1;
    return x || y;
  };

  const label = (el) => {
    if (el.matches("pre, div.highlight")) return "Code, scrolls sideways";
    if (el.matches(".fl-live-table")) return "Metrics of the live panel, scrolls sideways";
    if (el.closest(".cell_output")) return "Cell output, scrolls";
    return "Scrollable content";
  };

  function mark() {
    for (const el of document.querySelectorAll(BOXES)) {
      if (scrolls(el)) {
        if (el.hasAttribute("tabindex")) continue;
        el.setAttribute("tabindex", "0");
        el.dataset.flScroll = "1";
        // a table keeps its own role and takes its caption as its name; an equation keeps
        // MathJax's speech (a label would replace it)
        if (!el.matches("table, mjx-container") && !el.hasAttribute("role")) {
          el.setAttribute("role", "region");
          el.setAttribute("aria-label", label(el));
          el.dataset.flScrollRole = "1";
        }
      } else if (el.dataset.flScroll) {
        el.removeAttribute("tabindex");
        delete el.dataset.flScroll;
        if (el.dataset.flScrollRole) {
          el.removeAttribute("role");
          el.removeAttribute("aria-label");
          delete el.dataset.flScrollRole;
        }
      }
    }
  }

  let queued = false;
  const later = () => {
    if (queued) return;
    queued = true;
    requestAnimationFrame(() => { queued = false; mark(); });
  };

  // Animation players (matplotlib's jshtml) never start by themselves; with reduced motion
  // asked for, they also play once and stop rather than loop.
  function stillPlayers() {
    if (!window.matchMedia || !matchMedia("(prefers-reduced-motion: reduce)").matches) return;
    for (const once of document.querySelectorAll('.animation input[type=radio][value=once]')) {
      once.checked = true;
    }
  }

  // The side bars' toggles. pydata-sphinx-theme 0.17 and sphinx-book-theme 1.3 each bind
  // their handler to the first ".primary-toggle" of the page (and ".secondary-toggle"):
  // the header's, which the book theme hides. The button a reader sees, in the article
  // header, did nothing; on a phone the table of contents could not be opened at all. A
  // click on it is handed to the first one: the side bar opens as a dialog on a narrow
  // screen (pydata) or is shown and hidden beside the text on a wide one (book theme).
  function forwardToggles() {
    for (const kind of [".primary-toggle", ".secondary-toggle"]) {
      const [first, ...others] = document.querySelectorAll(kind);
      for (const button of others) {
        button.addEventListener("click", (e) => {
          e.preventDefault();
          first.click();
        });
      }
    }
  }

  // A solution's header ("Solution to Exercise 3.6") holds sphinx-exercise's link to its
  // exercise inside sphinx-togglebutton's toggle: a tap on the words followed the link, up
  // to the exercise, and left the solution closed. The link now opens and closes the
  // solution, as the rest of its header does (the exercise is just above it).
  function solutionHeaders() {
    document.addEventListener("click", (e) => {
      const link = e.target.closest?.(".solution.toggle > .admonition-title a[href]");
      if (!link) return;
      e.preventDefault();
      e.stopPropagation();
      link.closest(".admonition-title").querySelector(".toggle-button")?.click();
    }, true);
  }

  // An animation's frames carry matplotlib text a few px high (points drawn at 50-60 dpi).
  // Each player made by formation_lib says how high its smallest text is in its frames'
  // pixels (data-min-text-px, animation.min_text_px); it is shown wide enough for that
  // text to be at least 10 px, and scrolls sideways in its box where the page is narrower.
  const MIN_TEXT_PX = 10.5;
  function sizePlayers() {
    for (const box of document.querySelectorAll(".animation[data-min-text-px]")) {
      const img = box.querySelector("img");
      const px = Number(box.dataset.minTextPx);
      if (!img || !(px > 0)) continue;
      box.style.maxWidth = "100%";
      box.style.overflowX = "auto";
      const fit = () => {
        if (!img.naturalWidth) return;
        img.style.maxWidth = "none";
        img.style.height = "auto";
        img.style.width = `${Math.ceil(img.naturalWidth * Math.max(1, MIN_TEXT_PX / px))}px`;
        later();
      };
      if (img.complete && img.naturalWidth) fit();
      else img.addEventListener("load", fit, { once: true });
    }
  }

  function start() {
    forwardToggles();
    solutionHeaders();
    sizePlayers();
    mark();
    stillPlayers();
    window.addEventListener("resize", later);
    const article = document.querySelector(".bd-article") || document.body;
    // content drawn by scripts, and boxes shown by a tab or a disclosure (hidden, open)
    new MutationObserver(later).observe(article, {
      childList: true, subtree: true, attributes: true, attributeFilter: ["hidden", "open"],
    });
    window.MathJax?.startup?.promise?.then(later);
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
  window.addEventListener("load", later);
})();
