# Build the book with the README's `make book` on every push to main and publish _build/html
# to GitHub Pages with the official Pages actions. Every command is a make target, so what
# this workflow does is what a reader can do on their own machine. To publish a fork: set
# `repository:` in _config.yml, push to main, and choose "GitHub Actions" as the Pages
# source in the repository's settings (README, "Publish a fork").
name: Publish the book

on:
  push:
    branches: [main]
  workflow_dispatch:

permissions:
  contents: read
  pages: write
  id-token: write

# One deployment at a time; a newer push waits rather than cancelling a deployment halfway.
concurrency:
  group: pages
  cancel-in-progress: false

jobs:
  build:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      # The Python the pinned requirements were measured with (binder/runtime.txt).
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - uses: actions/configure-pages@v5
      # The PDF is printed by the runner's Chromium (Debian's `chromium`, else the Google
      # Chrome the runner image ships; tools/book_pdf.py).
      - name: Build the book and its PDF (venv, vendored JavaScript, kernels, jupyter-book, Chromium)
        run: make site
      - uses: actions/upload-pages-artifact@v3
        with:
          path: _build/html

  deploy:
    needs: build
    runs-on: ubuntu-latest
    environment:
      name: github-pages
      url: ${{ steps.deployment.outputs.page_url }}
    steps:
      - id: deployment
        uses: actions/deploy-pages@v4
