// Live panels load their code when one nears the viewport (page weight, issue 27).
// live/panel.mjs imports uPlot, the engine and its helpers at once: about 0.25 MB that a
// page downloaded before the reader scrolled, although every panel of the book sits
// screens below the top. book/_ext/lean_pages.py puts this module on a page in place of
// panel.mjs; it imports panel.mjs when a panel, panel group or live widget comes within
// MARGIN of the viewport or a part of one takes focus, and panel.mjs then starts each
// panel as before (its own observer, tabs, widgets).
//
// The tab buttons of a panel group are in the page before panel.mjs handles them: a click
// or key on a group before the code is there starts the load and is replayed once
// panel.mjs has set its tabs up, so the first tap is not lost.

const ROOTS = ".fl-live-group, .fl-live, .fl-live-widget";
/** How near the viewport a panel's code starts loading: a fast scroll still finds it ready. */
const MARGIN = "800px 0px";
const PANEL = new URL("./live/panel.mjs", import.meta.url).href;

let loading = null;
let ready = false;

function load() {
  loading ??= import(PANEL).then(() => { ready = true; }, (err) => {
    for (const root of document.querySelectorAll(ROOTS)) {
      if (root.closest(".fl-live-group") && !root.matches(".fl-live-group")) continue;
      const note = document.createElement("p");
      note.className = "fl-live-error";
      note.setAttribute("role", "alert");
      note.textContent = `This live panel could not load its code (${err.message}).`;
      root.prepend(note);
    }
    throw err;
  });
  return loading;
}

/** The keys panel.mjs's tabs handle (Enter and Space arrive as clicks). */
const TAB_KEYS = new Set(["ArrowLeft", "ArrowRight", "Home", "End"]);

/** A click or tab key on a panel group's tab before panel.mjs runs: load, then replay. */
function replayEarly(e) {
  const tab = !ready && e.target.closest?.(".fl-live-group [role=tab]");
  if (!tab || (e.type === "keydown" && !TAB_KEYS.has(e.key))) return;
  e.preventDefault();
  e.stopPropagation();
  const init = { key: e.key, code: e.code, bubbles: true, cancelable: true };
  load().then(() => {
    if (e.type === "click") tab.click();
    else tab.dispatchEvent(new KeyboardEvent("keydown", init));
  }, () => {});
}

function init() {
  const roots = [...document.querySelectorAll(ROOTS)];
  if (!roots.length) return;
  // the target of a page's "jump to the panel" link, as panel.mjs names it, before it runs
  const first = document.querySelector(".fl-live-group, .fl-live");
  if (first && !document.getElementById("live-panel")) first.id = "live-panel";
  const early = ["click", "keydown"];
  const loaded = () => early.forEach((t) => document.removeEventListener(t, replayEarly, true));
  const start = () => load().then(loaded, loaded);
  early.forEach((t) => document.addEventListener(t, replayEarly, true));
  document.addEventListener("focusin", (e) => {
    if (e.target.closest?.(ROOTS)) start();
  });
  if (typeof IntersectionObserver === "undefined") { start(); return; }
  const io = new IntersectionObserver((entries) => {
    if (entries.some((e) => e.isIntersecting)) { io.disconnect(); start(); }
  }, { rootMargin: MARGIN });
  roots.forEach((r) => io.observe(r));
}

if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init);
else init();
