"""Sphinx extension: live panels on the static pages (sliders that re-simulate in the browser).

Loaded from ``_config.yml`` (``sphinx.local_extensions``). A notebook code cell tagged
``fl-live`` is rendered, at build time, as live-panel HTML *instead of* its stored output
(the ipywidgets panel, which needs a kernel); in Jupyter, Voilà and Colab the same cell
still shows the ipywidgets panel. What to render comes from the cell's metadata key
``fl_live``:

``{"panels": [{"scenario": "line-ism", "followers": "ISM", "title": "ISM"}, ...]}``
    One chapter-4 panel per entry (several: one tab each). ``followers`` is what
    :func:`formation_lib.interactive.params.resolve_targets` accepts (default: every
    follower with the first one's controller kind); ``title`` names the tab.
``{"widget": KIND, "values": {...}}``, KIND one of ``WIDGETS``
    The chapter-1 drive widget, the chapter-2 geometry widget, one of chapter 3's
    sliding-mode panels (``formation_lib.studies._sliding_internal``) or of its controller
    pages' widgets (``formation_lib.studies._ch3_internal``), with its starting values.
``{"unsupported": "why"}``
    A panel the browser cannot run yet: the page says plainly that it runs in Python,
    with the reason, and offers the Binder and Colab buttons for the notebook instead
    of dead sliders.

The panel HTML carries the scenario (``data-spec``, the JSON of
:meth:`formation_lib.Scenario.to_dict`), the parameter model (``data-model``,
:func:`formation_lib.interactive.params.panel_spec`: sliders, ranges, labels and the
bindings of each slider into the scenario) and the thesis' values where it gives them
(``data-thesis``); ``book/_static/live/panel.mjs`` (added, as a module script, only to
the pages that have panels) builds the sliders and figures from them. The contract is
documented in ``book/live-panels.md``.

The directive ``live-panel`` puts the same panel in a Markdown page::

    ```{live-panel} analysis-fixed
    :followers: ISM
    ```
"""

from __future__ import annotations

import html
import json
from typing import Any

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.application import Sphinx
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)

TAG = "fl-live"
METADATA_KEY = "fl_live"
#: Module entry point and stylesheet, relative to ``_static``.
PANEL_JS = "live/panel.mjs"
PANEL_CSS = "live/panel.css"
#: uPlot's own stylesheet (vendored with it by tools/vendor_assets.py).
UPLOT_CSS = "vendor/uplot/uPlot.min.css"
WIDGETS = ("unicycle-drive", "formation-geometry", "scalar-smc", "ism-sampled", "realism",
           "safety", "scale", "ism-layer", "pid-roots", "bs-gains", "tuning", "comparison")


def _attr(value: Any) -> str:
    """An HTML attribute value (JSON for anything that is not a string)."""
    text = value if isinstance(value, str) else json.dumps(value, allow_nan=False)
    return html.escape(text, quote=True)


def scenario_json(scenario) -> dict:
    """The scenario as the JSON object the engine reads (the TOML schema)."""
    to_json = getattr(scenario, "to_json", None)
    if callable(to_json):
        return json.loads(to_json())
    return scenario.to_dict()


def _thesis_module():
    try:
        from formation_lib.thesis import data as thesis  # layered package
    except ImportError:
        from formation_lib import thesis
    return thesis


def thesis_values(scenario_name: str, followers: list[str]) -> dict:
    """The thesis' printed indices for these followers of ``scenario_name``.

    ``{"tables": {"separation": "4.2", ...}, "values": {follower: {"separation": {"ISE":
    ..., "convergence_time": ...}, ...}}}``; empty ``values`` where the thesis prints none.
    """
    thesis = _thesis_module()
    indices = ("ISE", "ITSE", "IAE", "ITAE")
    tables: dict[str, str] = {}
    values: dict[str, dict] = {}
    for number, (_caption, scenario, error) in thesis.TABLE_CAPTIONS.items():
        if scenario != scenario_name:
            continue
        if error is None:  # Table 4.1: convergence times
            for err, per in thesis.CONVERGENCE_TABLE_4_1.items():
                for name in followers:
                    if name in per and per[name] is not None:
                        values.setdefault(name, {}).setdefault(err, {})[
                            "convergence_time"] = per[name]
            tables["convergence_time"] = number
            continue
        tables[error] = number
        for name in followers:
            row = thesis.TABLES.get(number, {}).get(name)
            if row is not None:
                values.setdefault(name, {}).setdefault(error, {}).update(zip(indices, row))
    return {"tables": tables, "values": values}


def panel_html(scenario: str, followers: str | list[str] | None = None,
               title: str | None = None) -> str:
    """The HTML of one live chapter-4 panel (see the module docstring)."""
    import formation_lib as fl
    from formation_lib.interactive.params import panel_spec

    sc = fl.load_scenario(scenario)
    model = panel_spec(sc, followers)
    spec = scenario_json(sc)
    thesis = thesis_values(sc.name, model["targets"])
    label = title or f"{sc.name}: {model['controller']} on {', '.join(model['targets'])}"
    return (f'<div class="fl-live" data-scenario="{_attr(sc.name)}" '
            f'data-followers="{_attr(" ".join(model["targets"]))}" '
            f'data-title="{_attr(label)}" data-spec="{_attr(spec)}" '
            f'data-model="{_attr(model)}" data-thesis="{_attr(thesis)}">'
            f'<p class="fl-live-loading">Live panel <b>{html.escape(label)}</b>: it runs the '
            "simulation in your browser, with no kernel and no network; it needs JavaScript "
            "and a page served over http (not opened from a file).</p></div>")


def widget_html(widget: str, values: dict | None = None) -> str:
    """The HTML of a live widget (chapter 1's drive, chapter 2's geometry, chapter 3's
    sliding-mode panels)."""
    if widget not in WIDGETS:
        raise ValueError(f"live widget must be one of {', '.join(WIDGETS)}, got {widget!r}")
    from formation_lib.interactive import _widgets_internal as fg
    from formation_lib.studies import _ch3_internal as c3
    from formation_lib.studies import _sliding_internal as sd
    from formation_lib.studies import _twins_internal as lt

    make = {"unicycle-drive": fg.drive_controls, "formation-geometry": fg.geometry_controls,
            "scalar-smc": sd.scalar_smc_controls, "ism-sampled": sd.ism_sampled_controls,
            "realism": lt.realism_controls, "safety": lt.safety_controls,
            "scale": lt.scale_controls, "ism-layer": c3.ism_layer_controls,
            "pid-roots": c3.pid_roots_controls, "bs-gains": c3.bs_gains_controls,
            "tuning": lt.tuning_controls, "comparison": lt.comparison_controls}
    controls = make[widget](**(values or {}))
    model = {"widget": widget, "controls": [_control_dict(c) for c in controls]}
    if widget == "ism-sampled":
        # the scenario the run starts from; the page sets only epsilon and the rate
        model["spec"] = sd.ism_sampled_spec()
    if widget == "ism-layer":
        model["spec"] = c3.ism_layer_spec()
    if widget == "bs-gains":
        model["spec"] = c3.bs_gains_spec()
    if widget == "realism":
        model.update(lt.realism_model())
    if widget == "safety":
        model.update(lt.safety_model())
    if widget == "scale":
        model.update(lt.scale_model())
    if widget == "tuning":
        model.update(lt.tuning_model())
    if widget == "comparison":
        model.update(lt.comparison_model())
    return (f'<div class="fl-live-widget" data-widget="{_attr(widget)}" '
            f'data-model="{_attr(model)}"><p class="fl-live-loading">Live widget: it runs in '
            "your browser; it needs JavaScript and a page served over http.</p></div>")


def _control_dict(c) -> dict:
    d = {"key": c.key, "label": c.label, "kind": c.kind, "value": c.value, "unit": c.unit,
         "group": c.group}
    if c.kind == "float":
        d.update(min=c.min, max=c.max, step=c.step)
    elif c.kind == "bool":
        pass
    else:
        d["options"] = list(c.options)
    return d


def launch_links(app: Sphinx, docname: str) -> str:
    """Binder and Colab links for the notebook of ``docname`` (as the page header has)."""
    opts = app.config.html_theme_options or {}
    repo_url = str(opts.get("repository_url") or "").rstrip("/")
    branch = opts.get("repository_branch") or "main"
    launch = opts.get("launch_buttons") or {}
    if "github.com/" not in repo_url:
        return ""
    repo = repo_url.split("github.com/", 1)[1]
    prefix = str(opts.get("path_to_docs") or "").strip("/")
    notebook = "/".join(p for p in (prefix, docname + ".ipynb") if p)
    links = []
    binder = str(launch.get("binderhub_url") or "").rstrip("/")
    if binder:
        ui = "lab/tree" if launch.get("notebook_interface", "classic") == "jupyterlab" else "tree"
        links.append(f'<a class="fl-launch" href="{binder}/v2/gh/{repo}/{branch}?urlpath='
                     f'{ui}/{notebook}">Launch on Binder</a>')
    colab = str(launch.get("colab_url") or "").rstrip("/")
    if colab:
        links.append(f'<a class="fl-launch" href="{colab}/github/{repo}/blob/{branch}/'
                     f'{notebook}">Open in Colab</a>')
    return " ".join(links)


def unsupported_html(app: Sphinx, docname: str, reason: str) -> str:
    """The plain note that replaces a panel the browser engine cannot run."""
    links = launch_links(app, docname)
    return ('<div class="fl-live-unsupported" role="note"><p><b>This explorer runs in '
            f"Python</b>: {html.escape(reason)} This page shows the results computed when "
            "the book was built and no sliders for it; to change its settings, open the "
            "notebook" + (f": {links}" if links else " in Jupyter.") + "</p></div>")


def _group_html(parts: list[tuple[str, str]]) -> str:
    if len(parts) == 1:
        return parts[0][1]
    tabs = "".join(f'<button type="button" role="tab" class="fl-live-tab" '
                   f'aria-selected="{"true" if i == 0 else "false"}">{html.escape(t)}</button>'
                   for i, (t, _) in enumerate(parts))
    panes = "".join(f'<div role="tabpanel" class="fl-live-pane"{"" if i == 0 else " hidden"}>'
                    f"{body}</div>" for i, (_, body) in enumerate(parts))
    return (f'<div class="fl-live-group"><div role="tablist" class="fl-live-tabs">{tabs}</div>'
            f"{panes}</div>")


def cell_html(app: Sphinx, docname: str, meta: Any) -> str:
    """Live HTML for a cell's ``fl_live`` metadata (raises ValueError when malformed)."""
    if not isinstance(meta, dict):
        raise ValueError(f"cell metadata {METADATA_KEY!r} must be an object, got {meta!r}")
    if "unsupported" in meta:
        return unsupported_html(app, docname, str(meta["unsupported"]))
    if "widget" in meta:
        return widget_html(str(meta["widget"]), meta.get("values"))
    panels = meta.get("panels")
    if not isinstance(panels, list) or not panels:
        raise ValueError(f"cell metadata {METADATA_KEY!r} needs 'panels' (a non-empty list), "
                         "'widget' or 'unsupported'")
    parts = []
    for p in panels:
        title = p.get("title") or p["scenario"]
        parts.append((title, panel_html(p["scenario"], p.get("followers"), title)))
    return _group_html(parts)


def _raw(text: str) -> nodes.raw:
    return nodes.raw("", text, format="html")


def replace_live_cells(app: Sphinx, doctree: nodes.document) -> None:
    """Put live HTML in place of the stored output of every cell tagged ``fl-live``."""
    docname = app.env.docname
    found = False
    for cell in list(doctree.findall(nodes.container)):
        if cell.get("nb_element") != "cell_code":
            continue
        meta = cell.get("cell_metadata") or {}
        if TAG not in (meta.get("tags") or []):
            continue
        try:
            body = cell_html(app, docname, meta.get(METADATA_KEY))
        except Exception as exc:  # noqa: BLE001 - any failure becomes a build warning
            logger.warning("live panel cell: %s: %s", type(exc).__name__, exc, location=cell,
                           type="live_panels", subtype="cell")
            continue
        outputs = [c for c in cell.children if isinstance(c, nodes.container)
                   and c.get("nb_element") == "cell_code_output"]
        for old in outputs:
            cell.remove(old)
        out = nodes.container(nb_element="cell_code_output", classes=["cell_output",
                                                                      "fl-live-output"])
        out += _raw(body)
        cell += out
        found = True
    if found:
        app.env.metadata.setdefault(docname, {})["fl_live"] = True


class LivePanelDirective(SphinxDirective):
    """``{live-panel} SCENARIO`` with ``:followers:`` and ``:title:`` (a chapter-4 panel)."""

    required_arguments = 1
    option_spec = {"followers": directives.unchanged, "title": directives.unchanged}

    def run(self) -> list[nodes.Node]:
        followers = self.options.get("followers")
        try:
            body = panel_html(self.arguments[0], followers or None, self.options.get("title"))
        except ValueError as exc:
            raise self.error(f"live-panel: {exc}") from exc
        self.env.metadata.setdefault(self.env.docname, {})["fl_live"] = True
        return [_raw(body)]


def add_assets(app: Sphinx, pagename: str, templatename: str, context: dict,
               doctree: Any) -> None:
    """The panel's module script and stylesheet, on the pages that have live panels."""
    if app.env.metadata.get(pagename, {}).get("fl_live"):
        app.add_js_file(PANEL_JS, type="module")
        app.add_css_file(UPLOT_CSS)
        app.add_css_file(PANEL_CSS)


def setup(app: Sphinx) -> dict:
    app.connect("doctree-read", replace_live_cells)
    app.connect("html-page-context", add_assets)
    app.add_directive("live-panel", LivePanelDirective)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
