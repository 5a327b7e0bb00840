# GitHub Actions: the same entry point as every other CI of this project (.ci/run: bootstrap the
# pinned virtualenv and the colcon overlay, then `make test`). It cannot run on the development
# machines; keep it to what .ci/run needs: a checkout and Python 3.11.
name: ci

on:
  push:
  pull_request:

jobs:
  test:
    runs-on: ubuntu-24.04
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: '3.11'
      - name: make test (through .ci/run)
        run: bash .ci/run
