# Release build: one abi3 wheel (CPython >= 3.11) per platform, and the sdist, kept as the
# run's artifacts. Runs on a version tag or by hand; publishing stays a separate manual step
# (`maturin upload dist/*`).
name: release

on:
  push:
    tags: ["v*"]
  workflow_dispatch:

jobs:
  wheels:
    name: wheel ${{ matrix.os }} ${{ matrix.target }}
    runs-on: ${{ matrix.os }}
    strategy:
      fail-fast: false
      matrix:
        include:
          - { os: ubuntu-latest, target: x86_64, native: true }
          - { os: ubuntu-latest, target: aarch64, native: false }
          - { os: macos-13, target: x86_64, native: true }
          - { os: macos-14, target: aarch64, native: true }
          - { os: windows-latest, target: x64, native: true }
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - uses: PyO3/maturin-action@v1
        with:
          target: ${{ matrix.target }}
          manylinux: auto
          args: --release --out dist
      - name: install the wheel and run it (no compiler involved)
        if: matrix.native
        shell: bash
        run: |
          python -m pip install --only-binary ddmpc_rs dist/*.whl
          ddmpc --version
          ddmpc simulate --no-figures --json --out smoke
      - uses: actions/upload-artifact@v4
        with:
          name: wheel-${{ matrix.os }}-${{ matrix.target }}
          path: dist

  sdist:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: PyO3/maturin-action@v1
        with:
          command: sdist
          args: --out dist
      - uses: actions/upload-artifact@v4
        with:
          name: sdist
          path: dist
