"""Fetch the book's JavaScript from the npm registry into ``book/_static/vendor/``.

A default Jupyter Book page loads MathJax, require.js and the ipywidgets
html-manager from public CDNs (and the live panels need a plotting library),
so a reader offline (or behind a firewall, or with a downloaded copy of the
book) sees raw LaTeX and no widgets. This script puts pinned copies of those
packages next to the book instead; the
book's ``_config.yml`` points at them (``mathjax_path``, ``nb_ipywidgets_js``);
the live panels import uPlot from ``vendor/uplot/uPlot.esm.js``.

How it works
------------
For each pinned package, ``npm pack NAME@VERSION`` downloads the package's
tarball only (no dependency tree: the files used are self-contained bundles),
through the ordinary npm client and its cache. The tarball's SHA-512 is checked
against the integrity pinned below, then the files the book needs are
extracted into a staging folder that replaces ``book/_static/vendor/`` in one
rename. A ``manifest.json`` records what was vendored; a second run with the
same pins finds it and does nothing (so ``make book`` stays fast and works
offline once the assets are in place).

Each package's folder gets a ``LICENSE`` file beside the vendored copy: the package's
own (``licence``, a path inside its tarball), or, for a tarball that carries none, the
text its ``package.json`` names, kept under ``tools/licences/`` (committed).
``THIRD-PARTY.md`` lists them with versions; a unit test checks that it agrees.

Nothing fetched here is committed: ``book/_static/vendor/`` is git-ignored.

Usage::

    python tools/vendor_assets.py            # fetch if missing or out of date
    python tools/vendor_assets.py --check    # exit 1 unless up to date
    python tools/vendor_assets.py --force    # fetch again

The npm client is taken from ``$NPM`` (default ``npm``).
"""

from __future__ import annotations

import argparse
import base64
import fnmatch
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENDOR = ROOT / "book" / "_static" / "vendor"
LICENCES = ROOT / "tools" / "licences"
MANIFEST = "manifest.json"
FORMAT = 2  # bump when the layout below changes (2: a LICENSE in every package folder)


@dataclass(frozen=True)
class Package:
    """One pinned npm package and the files the book takes from it.

    ``strip`` is the folder inside the tarball that maps onto ``dest``;
    ``include`` are glob patterns relative to ``strip`` (``*`` matches across
    ``/``); ``extra`` are files (relative to the tarball root) copied to the
    top of ``dest`` for provenance. ``spdx`` is the package's licence identifier;
    ``licence`` the path of its licence file inside the tarball, copied to
    ``dest/LICENSE``, or ``""`` when the tarball has none and
    ``tools/licences/<dest>.LICENSE`` is copied instead.
    """

    name: str
    version: str
    integrity: str
    dest: str
    strip: str
    include: tuple[str, ...]
    spdx: str
    licence: str = ""
    extra: tuple[str, ...] = ("package/package.json",)


# Versions: MathJax 3 (the major version Jupyter Book 1 and Sphinx configure);
# html-manager 1.0.15 is the html-manager of ipywidgets 8.1 (same release as
# the installed jupyterlab-manager 5.0.x: widget model versions base 2.0.0,
# controls 2.0.0, output 1.0.0); require.js 2.3.8 (latest 2.x).
PACKAGES: tuple[Package, ...] = (
    Package(
        name="mathjax",
        version="3.2.2",
        integrity="sha512-Bt+SSVU8eBG27zChVewOicYs7Xsdt40qm4+UpHyX7k0/"
        "O9NliPc+x77k1/FEsPsjKPZGJvtRZM1vO+geW0OhGw==",
        dest="mathjax",
        strip="package/es5/",
        # The combined TeX/MathML -> CommonHTML component, plus what it loads on
        # demand: TeX extensions (autoload), CHTML fonts, the menu, a11y + speech.
        include=("tex-mml-chtml.js", "input/*", "output/chtml.js", "output/chtml/*",
                 "ui/*", "a11y/*", "sre/*", "adaptors/*"),
        spdx="Apache-2.0",
        licence="package/LICENSE",
    ),
    Package(
        name="@jupyter-widgets/html-manager",
        version="1.0.15",
        integrity="sha512-5thBIV6ymNgmPVOHvzx+gGy8ZSKmSazhtGw4/"
        "c4xJDVzRhG9PTeQsRjF3FUTopvFi//SABeNz1yp47bCrJ3CQA==",
        dest="html-manager",
        strip="package/dist/",
        # embed-amd.js defines base, controls, output and the manager as AMD
        # modules and renders the saved widget state on page load; the fonts
        # (Font Awesome) are fetched relative to the script's own URL.
        include=("embed-amd.js", "embed.js.LICENSE.txt", "*.woff2", "*.woff", "*.ttf",
                 "*.eot", "*.svg"),
        spdx="BSD-3-Clause",
    ),
    Package(
        name="requirejs",
        version="2.3.8",
        integrity="sha512-7/cTSLOdYkNBNJcDMWf+luFvMriVm7eYxp4BcFCsAX0wF421Vyce5SXP17c+"
        "Jd5otXKGNehIonFlyQXSowL6Mw==",
        dest="requirejs",
        strip="package/",
        include=("require.js",),
        spdx="MIT",
    ),
    # uPlot draws the live panels' figures (book/_static/live/panel.mjs imports the ES
    # module build); chosen over a plain canvas renderer of our own and over larger chart
    # libraries for its redraw time on 10^4-point series (benchmarks/bench_live_panels.py).
    Package(
        name="uplot",
        version="1.6.32",
        integrity="sha512-KIMVnG68zvu5XXUbC4LQEPnhwOxBuLyW1AHtpm6IKTXImkbLgkMy+"
        "jabjLgSLMasNuGGzQm/ep3tOkyTxpiQIw==",
        dest="uplot",
        strip="package/dist/",
        include=("uPlot.esm.js", "uPlot.min.css"),
        spdx="MIT",
        licence="package/LICENSE",
    ),
    # smol-toml parses a TOML scenario a reader drops or pastes onto a live panel
    # (book/_static/live/panel.mjs imports its ES module build on first use).
    Package(
        name="smol-toml",
        version="1.9.1",
        integrity="sha512-j7WyPdf0CJoutMzMoPLF/bVXHtKZIT9Rb4eGeEbWw8X2t5oirjPgpL+"
        "OpaENZrILYaXqYwnVH+qgUwVbl+pUJQ==",
        dest="smol-toml",
        strip="package/dist/",
        include=("*.js",),
        spdx="BSD-3-Clause",
        licence="package/LICENSE",
    ),
    # axe-core runs only in the accessibility test (tests/browser/test_a11y.py injects it
    # into each built page); no page of the book loads it. 4.14.1: it caches its colour
    # parse (axe-core issue 5295), which took most of a scan on the large pages in 4.10.
    Package(
        name="axe-core",
        version="4.14.1",
        integrity="sha512-FHfa+lmNjQZfJz1q8wKqIDwC6DExcHt/pkjNQb09a3NPjCKg2rhu5qb2S4r76ASy"
        "FNNtuFooJpZe37OgudVGtQ==",
        dest="axe-core",
        strip="package/",
        include=("axe.min.js",),
        spdx="MPL-2.0",
        licence="package/LICENSE",
    ),
)


def manifest_data() -> dict:
    """What a vendored tree built from the pins above records about itself."""
    data = {"format": FORMAT, "packages": [asdict(p) for p in PACKAGES]}
    return json.loads(json.dumps(data))  # tuples -> lists, as read back from the file


def sri(path: Path) -> str:
    """Subresource-integrity string (``sha512-<base64>``) of a file, as npm reports it."""
    h = hashlib.sha512()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return "sha512-" + base64.b64encode(h.digest()).decode("ascii")


def up_to_date(vendor: Path = VENDOR) -> bool:
    """True when ``vendor`` holds a complete tree made from the current pins."""
    try:
        recorded = json.loads((vendor / MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    if recorded.get("pins") != manifest_data():
        return False
    return all((vendor / rel).is_file() for rel in recorded.get("files", []))


def npm_pack(pkg: Package, workdir: Path) -> Path:
    """Download ``pkg``'s tarball with ``npm pack`` into ``workdir`` and verify it."""
    npm = os.environ.get("NPM", "npm")
    if shutil.which(npm) is None:
        raise SystemExit(f"vendor_assets: the npm client {npm!r} was not found; install Node.js "
                         "and npm (Debian: apt-get install nodejs npm) or set $NPM")
    spec = f"{pkg.name}@{pkg.version}"
    cmd = [npm, "pack", spec, "--json", "--prefer-offline", "--pack-destination", str(workdir)]
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"vendor_assets: `npm pack {spec}` failed:\n{proc.stderr.strip()}")
    try:
        filename = json.loads(proc.stdout)[0]["filename"]
    except (ValueError, LookupError, TypeError) as exc:
        raise SystemExit(f"vendor_assets: unexpected output of `npm pack {spec}`: "
                         f"{proc.stdout[:500]!r}") from exc
    # npm >= 7 names scoped tarballs "scope-name-version.tgz"
    tarball = workdir / Path(filename).name
    got = sri(tarball)
    if got != pkg.integrity:
        raise SystemExit(f"vendor_assets: integrity mismatch for {spec}:\n"
                         f"  pinned   {pkg.integrity}\n  received {got}")
    return tarball


def _selected(rel: str, patterns: tuple[str, ...]) -> bool:
    return any(fnmatch.fnmatchcase(rel, pat) for pat in patterns)


def extract(pkg: Package, tarball: Path, stage: Path) -> list[str]:
    """Copy the files ``pkg`` contributes from ``tarball`` into ``stage/pkg.dest``.

    Returns the written paths relative to ``stage``.
    """
    written: list[str] = []
    dest = stage / pkg.dest
    with tarfile.open(tarball, "r:gz") as tar:
        members = {m.name: m for m in tar.getmembers() if m.isfile()}
        picks: list[tuple[str, str]] = []
        for name in sorted(members):
            if name.startswith(pkg.strip) and _selected(name[len(pkg.strip):], pkg.include):
                picks.append((name, name[len(pkg.strip):]))
        for extra in pkg.extra:
            if extra not in members:
                raise SystemExit(f"vendor_assets: {pkg.name}@{pkg.version} has no {extra}")
            picks.append((extra, Path(extra).name))
        for pattern in pkg.include:
            if not any(_selected(rel, (pattern,)) for _, rel in picks):
                raise SystemExit(f"vendor_assets: {pkg.name}@{pkg.version}: pattern "
                                 f"{pattern!r} under {pkg.strip!r} matched no file")
        if pkg.licence:
            if pkg.licence not in members:
                raise SystemExit(f"vendor_assets: {pkg.name}@{pkg.version} has no {pkg.licence}")
            picks.append((pkg.licence, "LICENSE"))
        for name, rel in picks:
            target = (dest / rel).resolve()
            if dest.resolve() not in target.parents:
                raise SystemExit(f"vendor_assets: refusing to write outside {dest}: {name}")
            target.parent.mkdir(parents=True, exist_ok=True)
            src = tar.extractfile(members[name])
            assert src is not None
            with src, target.open("wb") as out:
                shutil.copyfileobj(src, out)
            written.append(target.relative_to(stage.resolve()).as_posix())
    if not pkg.licence:
        dest.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(licence_file(pkg), dest / "LICENSE")
        written.append(f"{pkg.dest}/LICENSE")
    return written


def licence_file(pkg: Package) -> Path:
    """The committed licence text of a package whose tarball carries none."""
    path = LICENCES / f"{pkg.dest}.LICENSE"
    if not path.is_file():
        raise SystemExit(f"vendor_assets: {pkg.name}@{pkg.version} has no licence file in its "
                         f"tarball and none at {path.relative_to(ROOT)}")
    return path


def vendor(force: bool = False, out: Path = VENDOR) -> bool:
    """Make ``out`` hold the pinned assets. Returns True when something was fetched."""
    if not force and up_to_date(out):
        return False
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="vendor-", dir=out.parent) as tmp:
        tmpdir = Path(tmp)
        downloads = tmpdir / "npm"
        stage = tmpdir / "stage"
        downloads.mkdir()
        stage.mkdir()
        files: list[str] = []
        for pkg in PACKAGES:
            tarball = npm_pack(pkg, downloads)
            files += extract(pkg, tarball, stage)
            print(f"vendor_assets: {pkg.name}@{pkg.version} -> {pkg.dest}/ "
                  f"({sum(1 for f in files if f.startswith(pkg.dest + '/'))} files)")
        (stage / MANIFEST).write_text(json.dumps({"pins": manifest_data(), "files": files},
                                                 indent=1) + "\n")
        old = tmpdir / "old"
        if out.exists():
            out.rename(old)
        stage.rename(out)
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="exit 1 unless up to date")
    parser.add_argument("--force", action="store_true", help="fetch even if up to date")
    args = parser.parse_args(argv)
    if args.check:
        ok = up_to_date()
        print("vendor_assets: " + ("up to date" if ok else f"missing or stale: {VENDOR}"))
        return 0 if ok else 1
    if not vendor(force=args.force):
        print("vendor_assets: up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
