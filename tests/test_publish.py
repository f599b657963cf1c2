"""Publishable by one edit (issue 23): licences, citation, changelog, version, workflows, and
the one repository setting.

The one-edit test builds a small copy of the book (the home page and one notebook, with
the real ``_config.yml``, extensions and static files) in which ``repository:`` names
another repository and branch, then checks every built page, download and notebook: the
buttons and links lead to the new repository, nothing names the old one, and the
notebook's Colab set-up cell, run from the downloaded notebook in a stand-in for Colab that
opened it through the page's Colab button, installs from the new repository.
"""

from __future__ import annotations

import datetime
import json
import re
import shutil
import subprocess
import sys
import tarfile
import tomllib
from pathlib import Path
from typing import NamedTuple

import pytest
import yaml
from test_setup_cell import colab_session_path, run_setup_cell

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import vendor_assets  # noqa: E402

CONFIG = yaml.safe_load((ROOT / "_config.yml").read_text(encoding="utf-8"))
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
VERSION = PYPROJECT["project"]["version"]
#: Where the one-edit test moves the book.
NEW_URL, NEW_BRANCH = "https://github.com/someone-else/moved-book", "publish-test"
NOTEBOOK = "notebooks/ch1-unicycle"


def repository() -> tuple[str, str]:
    repo = CONFIG["repository"]
    return str(repo["url"]).rstrip("/"), str(repo.get("branch", "main"))


def tracked_files() -> list[Path]:
    """The repository's files: git's list when there is one, else a walk of the tree."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True).stdout.decode()
        return [ROOT / name for name in out.split("\0") if name]
    except (OSError, subprocess.CalledProcessError):
        skip = {".git", ".venv", "_build", "node_modules", "vendor", "__pycache__", ".peers"}
        return [p for p in ROOT.rglob("*") if p.is_file() and not skip & set(p.parts)]


def texts(paths):
    for path in paths:
        try:
            yield path, path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue  # binary (PNG, npz) or gone


# --- One repository setting -------------------------------------------------------------


def test_the_repository_url_is_written_in_config_alone():
    url, _ = repository()
    owner_repo = url.split("github.com/", 1)[1]
    naming = sorted(str(p.relative_to(ROOT)) for p, text in texts(tracked_files())
                    if owner_repo in text and p.name != "_config.yml")
    assert naming == [], f"these files name the repository; take it from _config.yml: {naming}"


@pytest.fixture(scope="module")
def moved_book(tmp_path_factory) -> Path:
    """A small copy of the book with ``repository:`` moved, built with jupyter-book."""
    old_url, old_branch = repository()
    src = tmp_path_factory.mktemp("moved") / "book-copy"
    src.mkdir()
    shutil.copytree(ROOT / "book", src / "book", ignore=shutil.ignore_patterns("vendor"))
    (src / "notebooks").mkdir()
    shutil.copy(ROOT / f"{NOTEBOOK}.ipynb", src / "notebooks")
    shutil.copy(ROOT / "pyproject.toml", src)
    config = (ROOT / "_config.yml").read_text(encoding="utf-8")
    moved = config.replace(f"url: {old_url}", f"url: {NEW_URL}").replace(
        f"branch: {old_branch}", f"branch: {NEW_BRANCH}")
    assert moved.count(NEW_URL) == 1 and old_url not in moved  # the one edit
    (src / "_config.yml").write_text(moved, encoding="utf-8")
    (src / "_toc.yml").write_text(f"format: jb-book\nroot: book/intro\nchapters:\n"
                                  f"  - file: {NOTEBOOK}\n", encoding="utf-8")
    jb = Path(sys.executable).with_name("jupyter-book")
    proc = subprocess.run([str(jb), "build", str(src)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return src


def _hrefs(html: str) -> list[str]:
    return re.findall(r'href="([^"]+)"', html)


def test_the_moved_book_names_the_old_repository_nowhere(moved_book):
    old_url, _ = repository()
    owner_repo = old_url.split("github.com/", 1)[1]
    built = [p for p in (moved_book / "_build").rglob("*") if p.is_file()]
    sources = [p for p in moved_book.rglob("*") if p.is_file() and "_build" not in p.parts]
    tests = [p for p in (ROOT / "tests").rglob("*") if p.is_file()]
    naming = [str(p) for p, text in texts(built + sources + tests) if owner_repo in text]
    assert naming == []
    assert any(NEW_URL in text for _, text in texts(built))


def test_the_moved_book_buttons_lead_to_the_new_repository(moved_book):
    html = (moved_book / "_build/html" / f"{NOTEBOOK}.html").read_text(encoding="utf-8")
    hrefs = _hrefs(html)
    repo = NEW_URL.split("github.com/", 1)[1]
    nb = f"{NOTEBOOK}.ipynb"
    launch = CONFIG["launch_buttons"]
    binder = str(launch["binderhub_url"]).rstrip("/")
    colab = str(launch["colab_url"]).rstrip("/")
    expected = {
        "repository": NEW_URL,
        "suggest edit": f"{NEW_URL}/edit/{NEW_BRANCH}/{nb}",
        "Binder": f"{binder}/v2/gh/{repo}/{NEW_BRANCH}?urlpath=lab/tree/{nb}",
        "Colab": f"{colab}/github/{repo}/blob/{NEW_BRANCH}/{nb}",
        "licence (code)": f"{NEW_URL}/blob/{NEW_BRANCH}/LICENSE",
        "licence (text)": f"{NEW_URL}/blob/{NEW_BRANCH}/LICENSE-CONTENT",
        "citation": f"{NEW_URL}/blob/{NEW_BRANCH}/CITATION.cff",
    }
    missing = {what: url for what, url in expected.items() if url not in hrefs}
    assert not missing, missing
    issues = [h for h in hrefs if h.startswith(f"{NEW_URL}/issues/new?")]
    assert issues, "no 'open issue' button"


def test_the_moved_book_downloads_and_search_work_offline(moved_book):
    html_dir = moved_book / "_build/html"
    for page, source in ((NOTEBOOK, f"{NOTEBOOK}.ipynb"), ("book/intro", "book/intro.md")):
        html = (html_dir / f"{page}.html").read_text(encoding="utf-8")
        href = next((h for h in _hrefs(html) if h.endswith(f"_sources/{source}")), None)
        assert href, f"{page}: no download link to its source {source}"
        target = (html_dir / page).parent / href
        assert target.is_file(), f"{page}: the download {href} is not in the built book"
    nb = json.loads((html_dir / "_sources" / f"{NOTEBOOK}.ipynb").read_text(encoding="utf-8"))
    assert nb["cells"] and nb["nbformat"] == 4
    # Search is Sphinx's own: a local index and page, no script from another host.
    index = (html_dir / "searchindex.js").read_text(encoding="utf-8")
    assert "unicycl" in index  # the notebook's words are indexed (stemmed)
    search = (html_dir / "search.html").read_text(encoding="utf-8")
    remote = re.findall(r'<script[^>]+src="((?:https?:)?//[^"]+)"', search)
    assert remote == []


def test_the_moved_book_footer_states_licences_and_version(moved_book):
    html = (moved_book / "_build/html/book/intro.html").read_text(encoding="utf-8")
    footer = re.search(r'<p class="fl-footer">(.*?)</p>', html, re.S)
    assert footer, "no licence footer"
    text = re.sub(r"<[^>]+>", "", footer.group(1))
    assert "CC BY 4.0" in text and "BSD 3-Clause" in text
    assert f"version {VERSION}" in text


def test_the_footer_version_comes_from_pyproject_else_the_installed_package(tmp_path):
    from importlib.metadata import version

    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    import publish

    assert publish.book_version(ROOT) == VERSION
    assert publish.book_version(tmp_path) == version("formation_lib")
    (tmp_path / "pyproject.toml").write_text('[project]\nname = "x"\n', encoding="utf-8")
    with pytest.raises(ValueError, match="no \\[project\\] version"):
        publish.book_version(tmp_path)


def test_in_colab_the_moved_notebook_installs_from_the_new_repository(moved_book):
    html_dir = moved_book / "_build/html"
    html = (html_dir / f"{NOTEBOOK}.html").read_text(encoding="utf-8")
    colab = str(CONFIG["launch_buttons"]["colab_url"]).rstrip("/")
    button = next(h for h in _hrefs(html) if h.startswith(f"{colab}/github/"))
    github = "https://github.com/" + button.split("/github/", 1)[1]
    repo_url, rest = github.split("/blob/", 1)
    branch, notebook = rest.split("/", 1)
    downloaded = json.loads((html_dir / "_sources" / f"{NOTEBOOK}.ipynb").read_text("utf-8"))
    cell = next(c for c in downloaded["cells"] if c["cell_type"] == "code")
    report, _ = run_setup_cell("colab", colab_session_path(repo_url, branch, notebook),
                               source="".join(cell["source"]))
    assert report["ok"], report["error"]
    assert report["calls"]["pip"] == [
        f'install --quiet "formation_lib @ git+{NEW_URL}@{NEW_BRANCH}"']


# --- Licences, third-party notices, citation, changelog, version --------------------------


def test_the_code_is_bsd_3_clause():
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("BSD 3-Clause License")
    for clause in ("Redistributions of source code must retain",
                   "Redistributions in binary form must reproduce",
                   "Neither the name of the copyright holder"):
        assert clause in text
    assert PYPROJECT["project"]["license"] == {"text": "BSD-3-Clause"}


def test_the_text_and_figures_are_cc_by_4():
    text = (ROOT / "LICENSE-CONTENT").read_text(encoding="utf-8")
    assert "Creative Commons Attribution 4.0 International Public License" in text
    for section in range(1, 9):  # the licence's eight sections, complete
        assert f"Section {section} --" in text, f"Section {section} missing"
    assert "never copies it at length" in text


def test_the_readme_states_the_licences_and_how_to_publish_a_fork():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for needle in ("BSD 3-Clause", "CC BY 4.0", "LICENSE-CONTENT", "THIRD-PARTY.md",
                   "CITATION.cff", "## Publish a fork", "_config.yml", "never copies it at length"):
        assert needle in readme, needle


def test_every_vendored_library_has_its_licence_and_a_third_party_entry():
    notices = (ROOT / "THIRD-PARTY.md").read_text(encoding="utf-8")
    rows = {cells[0]: cells[1:] for cells in
            ([c.strip() for c in line.strip("|").split("|")] for line in notices.splitlines()
             if line.startswith("| ") and not line.startswith("| Library"))}
    for pkg in vendor_assets.PACKAGES:
        assert pkg.name in rows, f"THIRD-PARTY.md does not list {pkg.name}"
        version, spdx, folder = rows[pkg.name][:3]
        assert (version, spdx, folder) == (pkg.version, pkg.spdx, f"`{pkg.dest}/`"), pkg.name
        if not pkg.licence:
            assert vendor_assets.licence_file(pkg).is_file()
    if vendor_assets.up_to_date():  # a vendored tree (make vendor) carries them too
        for pkg in vendor_assets.PACKAGES:
            assert (vendor_assets.VENDOR / pkg.dest / "LICENSE").is_file(), pkg.name


def _tarball(path: Path, files: dict[str, bytes]) -> Path:
    import io
    with tarfile.open(path, "w:gz") as tar:
        for name, data in files.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return path


def test_vendoring_puts_a_licence_beside_each_package(tmp_path):
    own = vendor_assets.Package(name="own", version="1.0.0", integrity="", dest="uplot",
                                strip="package/dist/", include=("a.js",), spdx="MIT",
                                licence="package/LICENSE")
    bare = vendor_assets.Package(name="bare", version="1.0.0", integrity="", dest="requirejs",
                                 strip="package/", include=("a.js",), spdx="MIT")
    files = {"package/package.json": b"{}", "package/dist/a.js": b"1", "package/a.js": b"2",
             "package/LICENSE": b"the package's own licence"}
    tgz = _tarball(tmp_path / "p.tgz", files)
    stage = tmp_path / "stage"
    written = vendor_assets.extract(own, tgz, stage) + vendor_assets.extract(bare, tgz, stage)
    assert "uplot/LICENSE" in written and "requirejs/LICENSE" in written
    assert (stage / "uplot/LICENSE").read_bytes() == b"the package's own licence"
    assert (stage / "requirejs/LICENSE").read_text() == vendor_assets.licence_file(
        bare).read_text()
    missing = vendor_assets.Package(name="m", version="1", integrity="", dest="uplot",
                                    strip="package/", include=("a.js",), spdx="MIT",
                                    licence="package/LICENCE.md")
    with pytest.raises(SystemExit, match="has no package/LICENCE.md"):
        vendor_assets.extract(missing, tgz, tmp_path / "stage2")


def test_the_citation_file_is_valid_cff_1_2_0():
    # cffconvert's own check is this schema (it ships it); cffconvert itself pins
    # jsonschema < 4, which the Jupyter stack cannot share, so the schema is kept in
    # tests/data (THIRD-PARTY.md) and checked with the jsonschema the stack has.
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((ROOT / "tests/data/cff-1.2.0-schema.json").read_text("utf-8"))
    validator = jsonschema.Draft7Validator(schema)
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert [e.message for e in validator.iter_errors(cff)] == []
    broken = {k: v for k, v in cff.items() if k != "authors"}
    assert not validator.is_valid(broken)  # the validator does check


def test_the_citation_file_cites_the_book_and_the_thesis():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    # The keys CFF 1.2.0 requires, with the types its schema gives them.
    assert cff["cff-version"] == "1.2.0"
    assert isinstance(cff["message"], str) and cff["message"].strip()
    assert cff["title"] == CONFIG["title"]
    assert cff["authors"] and all("name" in a or "family-names" in a for a in cff["authors"])
    assert cff["version"] == VERSION
    assert sorted(cff["license"]) == ["BSD-3-Clause", "CC-BY-4.0"]
    thesis = [r for r in cff["references"] if r["type"] == "thesis"]
    assert len(thesis) == 1
    thesis = thesis[0]
    # The bibliography is an independent record of the same thesis.
    bib = (ROOT / "book/references.bib").read_text(encoding="utf-8")
    entry = re.search(r"@mastersthesis\{yous2023,(.*?)\n\}", bib, re.S).group(1)
    bib_title = re.search(r"title\s*=\s*\{+(.*?)\}+,", entry).group(1)
    assert thesis["title"] == bib_title
    assert [(a["given-names"], a["family-names"]) for a in thesis["authors"]] == [
        ("Imene", "Yous"), ("Abdellah", "Bouhedir")]
    assert thesis["institution"]["name"] == "Saad Dahleb University"
    assert thesis["institution"]["city"] == "Blida"
    assert (thesis["year"], thesis["month"]) == (2023, 6)
    assert "Master" in thesis["thesis-type"]


def test_the_changelog_keeps_a_changelog():
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "Keep a Changelog" in text and "## [Unreleased]" in text
    releases = re.findall(r"^## \[(\d+\.\d+\.\d+)\] - (\d{4}-\d{2}-\d{2})$", text, re.M)
    assert releases, "no released version"
    assert releases[0][0] == VERSION, "the newest release is not pyproject.toml's version"
    versions = [tuple(map(int, v.split("."))) for v, _ in releases]
    dates = [datetime.date.fromisoformat(d) for _, d in releases]
    assert versions == sorted(versions, reverse=True) and dates == sorted(dates, reverse=True)
    kinds = set(re.findall(r"^### (\w+)", text, re.M))
    assert kinds <= {"Added", "Changed", "Deprecated", "Removed", "Fixed", "Security"}, kinds


def test_version_is_the_package_metadata():
    from importlib.metadata import version

    import formation_lib

    proc = subprocess.run([sys.executable, "-m", "formation_lib", "--version"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"formation_lib {version('formation_lib')}"
    assert formation_lib.__version__ == version("formation_lib") == VERSION


# --- Workflows ----------------------------------------------------------------------------

WORKFLOWS = ROOT / ".github" / "workflows"
OFFICIAL = {"actions/checkout", "actions/setup-python", "actions/configure-pages",
            "actions/upload-pages-artifact", "actions/deploy-pages"}


def make_targets() -> set[str]:
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    return set(re.findall(r"^([A-Za-z][\w.-]*)\s*:(?!=)", makefile, re.M))


class Recipe(NamedTuple):
    prerequisites: set[str]
    commands: str


def make_recipe(target: str) -> Recipe:
    """A Makefile rule's prerequisites and the text of its commands (tab-indented lines)."""
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    m = re.search(rf"^{re.escape(target)}\s*:(?!=)([^\n]*)\n((?:\t[^\n]*\n)*)", makefile, re.M)
    assert m, f"no make target {target}"
    return Recipe(set(m.group(1).split()), m.group(2))


def workflow(name: str) -> dict:
    return yaml.safe_load((WORKFLOWS / name).read_text(encoding="utf-8"))


def _steps(flow: dict):
    for job_name, job in flow["jobs"].items():
        for step in job.get("steps", []):
            yield job_name, step


def test_workflows_use_official_actions_and_call_only_make_targets_or_ci_run():
    targets = make_targets()
    assert {"book", "test"} <= targets
    flows = sorted(WORKFLOWS.glob("*.yml"))
    assert [p.name for p in flows] == ["ci.yml", "pages.yml"]
    for path in flows:
        for job, step in _steps(workflow(path.name)):
            if "uses" in step:
                action, _, ref = step["uses"].partition("@")
                assert action in OFFICIAL and re.fullmatch(r"v\d+", ref), (path.name, step)
            if "run" in step:
                for line in filter(None, (s.strip() for s in step["run"].splitlines())):
                    make = re.fullmatch(r"make ([\w.-]+(?: [\w.-]+)*)", line)
                    if make:
                        unknown = set(make.group(1).split()) - targets
                        assert not unknown, f"{path.name}: no make target {unknown}"
                    else:
                        assert line.endswith("bash .ci/run"), f"{path.name} {job}: {line!r}"


def test_pages_workflow_builds_the_site_with_its_pdf_and_deploys_the_html():
    flow = workflow("pages.yml")
    on = flow.get("on", flow.get(True))  # YAML 1.1 reads a bare `on` key as True
    assert on["push"]["branches"] == ["main"]
    assert flow["permissions"] == {"contents": "read", "pages": "write", "id-token": "write"}
    steps = [s for _, s in _steps(flow)]
    assert any(s.get("run") == "make site" for s in steps)
    # `make site` is the book plus its PDF, copied where the book's pages point to it.
    recipe = make_recipe("site")
    assert recipe.prerequisites >= {"book", "pdf"}
    assert "_build/pdf/book.pdf _build/html/book.pdf" in recipe.commands
    assert "`book.pdf` at the" in (ROOT / "book" / "how-to-read.md").read_text(encoding="utf-8")
    upload = next(s for s in steps if s.get("uses", "").startswith(
        "actions/upload-pages-artifact@"))
    assert upload["with"]["path"] == "_build/html"
    deploy = flow["jobs"]["deploy"]
    assert deploy["needs"] == "build" and deploy["environment"]["name"] == "github-pages"
    assert any(s.get("uses", "").startswith("actions/deploy-pages@") for s in deploy["steps"])


def test_ci_workflow_runs_ci_run_on_every_push_and_pull_request():
    flow = workflow("ci.yml")
    on = flow.get("on", flow.get(True))
    assert "push" in on and "pull_request" in on
    runs = [s["run"] for _, s in _steps(flow) if "run" in s]
    assert len(runs) == 1 and runs[0].endswith("bash .ci/run")
    assert (ROOT / ".ci" / "run").is_file()
