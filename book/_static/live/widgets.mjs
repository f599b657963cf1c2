// The chapter-1 drive widget and the chapter-2 geometry widget, live in the browser.
// Their sliders come from formation_lib.interactive.widgets.drive_controls /
// geometry_controls (data-model, written at build time); the geometry uses the engine's
// law functions generated from formation_lib/_laws.py (exact_step, separation_bearing,
// desired_point, relative_gamma), so the numbers are Python's.
//
// Each shown quantity carries data-quantity=NAME and its full-precision data-value
// (tests compare them with formation_lib).
import * as law from "./engine/laws.gen.mjs";
import { $R } from "./engine/runtime.mjs";
import { formatNumber, TAB, el } from "./common.mjs";
import { controlForm } from "./controls.mjs";

const SVGNS = "http://www.w3.org/2000/svg";
const SEGMENT_COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple",
                        "tab:brown", "tab:pink", "tab:olive", "tab:cyan"].map((k) => TAB[k]);
/** formation_lib.interactive.widgets.GEOMETRY_OFFSET: (dx m, dy m, dtheta rad). */
const GEOMETRY_OFFSET = [-0.3, 0.25, 0.6];

function svg(tag, attrs = {}) {
  const node = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, String(v));
  return node;
}

function step(pose, v, w, dt) {
  law.exact_step(pose[0], pose[1], pose[2], v, w, dt);
  return [$R[0], $R[1], $R[2]];
}

/** A drawing in metres: collects shapes, then fits them into a square SVG with equal scales. */
class Plot {
  constructor() { this.items = []; this.xs = []; this.ys = []; }
  pts(points) { for (const [x, y] of points) { this.xs.push(x); this.ys.push(y); } }
  line(points, style) { this.pts(points); this.items.push({ kind: "line", points, style }); }
  glyph(pose, size, color, alpha) {
    const [x, y, th] = pose;
    const pts = [[1, 0], [-0.7, 0.6], [-0.7, -0.6]].map(([a, b]) =>
      [x + size * (a * Math.cos(th) - b * Math.sin(th)), y + size * (a * Math.sin(th) + b * Math.cos(th))]);
    this.pts(pts);
    this.items.push({ kind: "poly", points: pts, style: { fill: color, "fill-opacity": 0.5 * alpha, stroke: color } });
  }
  dot(p, r, style) { this.pts([p]); this.items.push({ kind: "dot", p, r, style }); }
  text(p, s, style, dy = -6) { this.items.push({ kind: "text", p, s, style, dy }); }

  render(title) {
    const W = 480, H = 400, m = 36;
    let x0 = Math.min(...this.xs), x1 = Math.max(...this.xs);
    let y0 = Math.min(...this.ys), y1 = Math.max(...this.ys);
    if (!Number.isFinite(x0)) { x0 = -1; x1 = 1; y0 = -1; y1 = 1; }
    const span = Math.max(x1 - x0, y1 - y0, 0.5) * 1.1;
    const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    const scale = Math.min((W - 2 * m) / span, (H - 2 * m) / span);
    const X = (x) => W / 2 + (x - cx) * scale, Y = (y) => H / 2 - (y - cy) * scale;
    const root = svg("svg", { viewBox: `0 0 ${W} ${H}`, class: "fl-live-svg", role: "img",
                              "aria-label": title });
    root.append(svg("rect", { x: 0, y: 0, width: W, height: H, fill: "white" }));
    // grid and ticks every "nice" metre step
    const tick = [0.1, 0.2, 0.25, 0.5, 1, 2, 5, 10].find((s) => span / s <= 8) ?? 20;
    const grid = svg("g", { stroke: "rgba(0,0,0,0.1)", "font-size": 10, fill: "#444" });
    for (let v = Math.ceil((cx - span / 2) / tick) * tick; v <= cx + span / 2; v += tick) {
      grid.append(svg("line", { x1: X(v), x2: X(v), y1: m / 2, y2: H - m }));
      const t = svg("text", { x: X(v), y: H - m + 12, "text-anchor": "middle", stroke: "none" });
      t.textContent = formatNumber(v, 3);
      grid.append(t);
    }
    for (let v = Math.ceil((cy - span / 2) / tick) * tick; v <= cy + span / 2; v += tick) {
      grid.append(svg("line", { x1: m, x2: W - 4, y1: Y(v), y2: Y(v) }));
      const t = svg("text", { x: m - 4, y: Y(v) + 3, "text-anchor": "end", stroke: "none" });
      t.textContent = formatNumber(v, 3);
      grid.append(t);
    }
    root.append(grid);
    for (const it of this.items) {
      if (it.kind === "line") {
        root.append(svg("polyline", { points: it.points.map(([x, y]) => `${X(x)},${Y(y)}`).join(" "),
                                      fill: "none", ...it.style }));
      } else if (it.kind === "poly") {
        root.append(svg("polygon", { points: it.points.map(([x, y]) => `${X(x)},${Y(y)}`).join(" "), ...it.style }));
      } else if (it.kind === "dot") {
        root.append(svg("circle", { cx: X(it.p[0]), cy: Y(it.p[1]), r: it.r, ...it.style }));
      } else {
        const t = svg("text", { x: X(it.p[0]) + 6, y: Y(it.p[1]) + it.dy, "font-size": 13, ...it.style });
        t.textContent = it.s;
        root.append(t);
      }
    }
    const lx = svg("text", { x: W / 2, y: H - 6, "text-anchor": "middle", "font-size": 11 });
    lx.textContent = "x (m)";
    const ly = svg("text", { x: 10, y: H / 2, "font-size": 11, transform: `rotate(-90 10 ${H / 2})`, "text-anchor": "middle" });
    ly.textContent = "y (m)";
    root.append(lx, ly);
    return root;
  }
}

function deg(rad) { return rad * 180 / Math.PI; }

// ---------------------------------------------------------------- chapter 1: drive

function drawDrive(state) {
  const { v, omega, T, c } = state.values;
  if (!(c > 0)) return { message: `c must be > 0 m to draw the front point, got ${c}` };
  const plot = new Plot();
  const segs = [...state.segments, [v, omega, T]];
  let pose = [0, 0, 0];
  const ends = [pose];
  const paths = [];
  for (const [sv, sw, sT] of segs) {
    const poses = [];
    for (let i = 0; i < 80; i++) poses.push(step(pose, sv, sw, (sT * i) / 79));
    paths.push(poses);
    pose = poses[poses.length - 1];
    ends.push(pose);
  }
  const all = paths.flat();
  const xs = all.map((p) => p[0]), ys = all.map((p) => p[1]);
  const span = Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys), 0);
  const size = Math.min(0.4, Math.max(0.05, span / 25));
  paths.forEach((poses, k) => {
    const preview = k === paths.length - 1;
    const col = preview ? "#808080" : SEGMENT_COLORS[k % SEGMENT_COLORS.length];
    const style = { stroke: col, "stroke-width": 2, "stroke-dasharray": preview ? "2 3" : "none",
                    "stroke-opacity": preview ? 0.6 : 1 };
    plot.line(poses.map((p) => [p[0], p[1]]), style);
    plot.line(poses.map((p) => { law.front_point(p[0], p[1], p[2], c); return [$R[0], $R[1]]; }),
              { stroke: col, "stroke-width": 1, "stroke-dasharray": "5 4", "stroke-opacity": 0.6 });
    const [sv, sw] = segs[k];
    if (sw !== 0) {
      const rho = sv / sw, p0 = poses[0];
      const centre = [p0[0] - rho * Math.sin(p0[2]), p0[1] + rho * Math.cos(p0[2])];
      if (Math.abs(rho) < 4 * Math.max(span, 1)) plot.text(centre, "+", { fill: col });
    }
  });
  ends.forEach((p, k) => {
    const preview = k === ends.length - 1;
    plot.glyph(p, size, preview ? "#808080" : "#000000", preview ? 0.5 : k ? 0.9 : 0.5);
  });
  const end = pose;
  return { plot, title: `end pose: x = ${end[0].toFixed(2)} m, y = ${end[1].toFixed(2)} m, `
           + `θ = ${deg(law.wrap(end[2])).toFixed(0)}°`,
           quantities: { end_x: end[0], end_y: end[1], end_theta: law.wrap(end[2]),
                         segments: state.segments.length } };
}

// ---------------------------------------------------------------- chapter 2: geometry

function drawGeometry(state) {
  const { sigma_d, phi_d_deg, c, heading_deg, perturb } = state.values;
  if (!(sigma_d > 0)) {
    return { message: `sigma_d must be > 0 m: at sigma_d = 0 the desired point is the leader's `
                      + `axle centre and the bearing is undefined, got ${sigma_d}` };
  }
  if (!(c > 0)) return { message: `c must be > 0 m: at c = 0 the front point is the axle centre and det F = c / sigma = 0, got ${c}` };
  const thl = heading_deg * (Math.PI / 180), phid = phi_d_deg * (Math.PI / 180);
  const lp = [0, 0, thl];
  law.desired_point(0, 0, thl, sigma_d, phid);
  const Pd = [$R[0], $R[1]];
  let fp = [Pd[0] - c * Math.cos(thl), Pd[1] - c * Math.sin(thl), thl];
  if (perturb) fp = fp.map((q, i) => q + GEOMETRY_OFFSET[i]);
  law.front_point(fp[0], fp[1], fp[2], c);
  const Pf = [$R[0], $R[1]];
  law.separation_bearing(0, 0, thl, fp[0], fp[1], fp[2], c);
  const sigma = $R[0], phi = $R[1];
  if (sigma <= 0) return { message: "the follower's front point is on the leader's axle centre: the bearing is undefined" };
  const gamma = law.relative_gamma(phi, thl, fp[2]);
  const size = Math.min(0.3, Math.max(0.05, sigma_d / 8));
  const plot = new Plot();
  const reach = 1.2 * Math.max(sigma_d, sigma);
  plot.glyph(lp, size, "#000000", 0.8);
  plot.dot([0, 0], 3, { fill: "#000" });
  plot.line([[0, 0], [reach * Math.cos(thl), reach * Math.sin(thl)]], { stroke: "#000", "stroke-dasharray": "1 3" });
  plot.glyph(fp, size, TAB["tab:blue"], 0.8);
  plot.line([[fp[0], fp[1]], Pf], { stroke: TAB["tab:blue"], "stroke-width": 2 });
  plot.dot(Pf, 4, { fill: "white", stroke: TAB["tab:blue"], "stroke-width": 2 });
  plot.line([[0, 0], Pd], { stroke: TAB["tab:red"], "stroke-width": 1.2 });
  plot.dot(Pd, 5, { fill: TAB["tab:red"] });
  plot.text(Pd, "P_d", { fill: TAB["tab:red"] });
  plot.text(Pf, "P_f (front point)", { fill: TAB["tab:blue"] }, 16);   // below P_d's label
  plot.text([0, 0], "P_l (axle)", {}, 18);
  if (perturb) {
    plot.line([[0, 0], Pf], { stroke: TAB["tab:blue"], "stroke-dasharray": "4 3" });
    plot.line([Pf, Pd], { stroke: TAB["tab:purple"], "stroke-width": 1.5 });
  }
  return { plot, title: `σ = ${sigma.toFixed(2)} m, φ = ${deg(phi).toFixed(0)}°, γ = ${deg(gamma).toFixed(0)}°, `
           + `det F = c/σ = ${(c / sigma).toFixed(3)}`,
           quantities: { sigma, phi, gamma, det_F: c / sigma, P_d_x: Pd[0], P_d_y: Pd[1] } };
}

// ---------------------------------------------------------------- mounting

const STUDIES = new Set(["scalar-smc", "ism-sampled", "realism", "safety", "scale", "ism-layer",
                         "pid-roots", "bs-gains"]);

export function mountWidget(root) {
  if (root.flLive) return;
  if (root.dataset.widget === "tuning" || root.dataset.widget === "comparison") {
    // chapter 5's tuning and fair-comparison explorers: a Run button, Web Workers
    const [file, fn] = root.dataset.widget === "tuning" ? ["./tuning.mjs", "mountTuning"]
      : ["./comparison.mjs", "mountComparison"];
    import(file).then((m) => m[fn](root), (err) => {
      root.textContent = `This live widget could not start: ${err.message}`;
    });
    return;
  }
  if (STUDIES.has(root.dataset.widget)) {
    // chapter 3's sliding-mode panels: their own module (uPlot, the engine)
    import("./studies.mjs").then((m) => m.mountStudy(root), (err) => {
      root.textContent = `This live widget could not start: ${err.message}`;
    });
    return;
  }
  const model = JSON.parse(root.dataset.model);
  const state = { values: {}, segments: [] };
  for (const c of model.controls) state.values[c.key] = c.value;
  const { form, set } = controlForm({
    legend: model.widget === "unicycle-drive" ? "next segment" : "formation",
    values: state.values, controls: model.controls, onChange: () => schedule() });
  if (model.widget === "unicycle-drive") {
    const buttons = el("div", { class: "fl-live-buttons" });
    for (const [name, act] of [["drive", () => state.segments.push([state.values.v, state.values.omega, state.values.T])],
                               ["undo", () => state.segments.pop()],
                               ["reset", () => { state.segments.length = 0; }]]) {
      const b = el("button", { type: "button", name, text: name });
      b.addEventListener("click", () => { act(); schedule(); });
      buttons.append(b);
    }
    form.append(buttons);
  }
  const figure = el("div", { class: "fl-live-widget-fig" });
  const status = el("p", { class: "fl-live-status", role: "status", "aria-live": "polite" });
  const readouts = el("dl", { class: "fl-live-quantities" });
  root.textContent = "";
  root.append(form, el("div", { class: "fl-live-widget-view" }, figure, status, readouts));
  let scheduled = false, renders = 0;
  function schedule() {
    if (scheduled) return;
    scheduled = true;
    requestAnimationFrame(() => { scheduled = false; draw(); });
  }
  function draw() {
    const out = (model.widget === "unicycle-drive" ? drawDrive : drawGeometry)(state);
    figure.textContent = "";
    readouts.textContent = "";
    if (out.message) {
      status.textContent = out.message;
      status.className = "fl-live-status fl-live-error";
      root.dataset.state = "error";
    } else {
      figure.append(out.plot.render(out.title));
      status.textContent = out.title;
      status.className = "fl-live-status fl-live-ok";
      root.dataset.state = "ok";
      for (const [k, v] of Object.entries(out.quantities)) {
        readouts.append(el("dt", { text: k }), el("dd", { "data-quantity": k, "data-value": JSON.stringify(v),
                                                         text: formatNumber(v, 4) }));
      }
    }
    root.dataset.values = JSON.stringify({ ...state.values, segments: state.segments });
    renders += 1;
    root.dataset.renders = String(renders);
    root.dispatchEvent(new CustomEvent("fl-live-render", { detail: { renders } }));
  }
  root.flLive = { state, draw, set };
  draw();
}
