# The project's CI entry point, .ci/run (make test on a clean clone: lint, unit tests,
# notebooks, book build, browser tests), on every push and pull request. .ci/run installs
# Debian's chromium and npm itself when they are missing, which needs root on a hosted runner.
name: CI

on:
  push:
  pull_request:
  workflow_dispatch:

permissions:
  contents: read

jobs:
  test:
    runs-on: ubuntu-latest
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: .ci/run
        run: sudo --preserve-env env "PATH=$PATH" CI=true bash .ci/run
