title: "Formation Control, Interactively"
author: "The Formation Control, Interactively authors"
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [_build, .venv, "**.ipynb_checkpoints", README.md, tests, benchmarks, formation_lib, .pytest_cache, "**/.pytest_cache", .hypothesis, tools, node_modules, binder, .ruff_cache]

# The notebooks are executed, and their stored outputs compared with a fresh run, by nbval
# in `make test` (strict mode). The book renders those verified outputs, including the saved
# widget state, instead of executing everything a second time: half the CI time. The stall
# once blamed on a lost IOPub message was a client-side race (nbclient answering an Output
# widget on the shell socket while awaiting the reply; fixed by formation_lib.interactive.
# capture.panel), so build-time execution would now work; it stays off because nbval has
# already executed and checked every notebook by the time the book is built.
# `make execute` refreshes the stored outputs.
execute:
  execute_notebooks: "off"
  timeout: 600
  allow_errors: false
  stderr_output: remove-warn

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist
    - substitution
    - linkify

bibtex_bibfiles:
  - book/references.bib

# The one repository setting: moving the book (a fork, a new home) is this one edit. The
# repository, "open issue" and "suggest edit" buttons, the Binder and Colab launch buttons,
# the footer's licence and citation links (book/_ext/publish.py) and the tests read it from
# here; the notebooks' Colab set-up cell installs formation_lib from the repository Colab
# opened the notebook from (tools/setup_cell.py), so no notebook names it.
repository:
  url: https://github.com/formation-control-interactively/formation-control-interactively
  branch: main

html:
  use_repository_button: true
  use_issues_button: true
  use_edit_page_button: true
  home_page_in_navbar: true

launch_buttons:
  notebook_interface: jupyterlab
  binderhub_url: https://mybinder.org
  colab_url: https://colab.research.google.com

sphinx:
  extra_extensions:
    - sphinx_proof
    - sphinx_exercise
    - sphinx.ext.autodoc
    - sphinx.ext.napoleon
  local_extensions:
    offline_book: book/_ext
    # Cells tagged fl-live: live panels (sliders re-simulated in the browser, no kernel)
    # instead of their stored ipywidgets output; see book/live-panels.md.
    live_panels: book/_ext
    # The footer: licences, version (pyproject.toml), citation.
    publish: book/_ext
    # Text alternatives, named navigation toggles, keyboard-scrollable boxes, tables once
    # (book/accessibility.md).
    a11y_book: book/_ext
    # A page downloads what it shows: no widget manager without widget views, figures
    # loaded as they scroll into view (page weight, issue 27).
    lean_pages: book/_ext
    # Numbers of the live panels' models that the prose quotes, as MyST substitutions.
    model_values: book/_ext
  config:
    # The theme's asset macros without its Font Awesome script (book/_ext/lean_pages.py).
    templates_path: ["book/_templates"]
    bibtex_reference_style: author_year
    numfig: true
    math_numfig: true
    math_eqref_format: "({number})"
    autodoc_typehints: description
    autodoc_member_order: bysource
    napoleon_numpy_docstring: true
    napoleon_use_rtype: false
    nb_merge_streams: true
    # Python cross-references inside docstrings (numpy, scipy, own attributes) cannot be
    # resolved offline without intersphinx; every other reference stays nitpicky.
    nitpick_ignore_regex:
      - ["py:.*", ".*"]
    suppress_warnings: ["mystnb.unknown_mime_type"]
    # Offline book: MathJax 3, require.js and the ipywidgets html-manager are served from
    # book/_static/vendor/ (fetched from the npm registry by tools/vendor_assets.py, run by
    # `make book`; git-ignored), never from a CDN. Paths are relative to _static/.
    html_static_path: ["book/_static"]
    mathjax_path: vendor/mathjax/tex-mml-chtml.js
    # $...$ as in Jupyter, for widget labels (typeset through the shim below); the book's
    # own math is already delimited by MyST, and prose is outside MathJax's processed classes.
    mathjax3_config:
      tex:
        inlineMath: [["\\(", "\\)"], ["$", "$"]]
      # Every equation carries hidden MathML for screen readers (MathJax's assistive-mml,
      # on by default; stated here so that it stays on); speech and the equation explorer
      # are in MathJax's menu (book/how-to-read.md), loaded from the vendored a11y/ and sre/.
      options:
        menuOptions:
          settings:
            assistiveMml: true
    nb_ipywidgets_js:
      vendor/requirejs/require.js: {}
      widgets-require-config.js: {}
      vendor/html-manager/embed-amd.js: {}
    # html-manager 1.0 calls MathJax 2's Hub.Queue; this maps it onto MathJax 3 (after MathJax).
    html_js_files:
      - ["mathjax2-hub-shim.js", {"defer": "defer"}]
    # Wide tables, code, widgets and figures scroll inside their own box; the page never
    # scrolls sideways (at 390 px either).
    html_css_files:
      - fl-layout.css
