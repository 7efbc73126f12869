#!/usr/bin/env bash
# The Python package (python/): install it in a fresh virtual environment and
# run its tests and the example notebook, as CI does.
#   scripts/python.sh test [VENV]   -> VENV (default target/python-venv), then
#                                      pytest python/tests and examples/basins.ipynb
# The tests compare with the CLI, so the release binary is built first.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${2:-target/python-venv}

test() {
  cargo build --release --bin basins
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q --upgrade pip
  # What a user runs (README), then what the tests and the notebook use.
  "$venv/bin/pip" install ./python
  "$venv/bin/pip" install -q pytest tqdm matplotlib nbclient nbformat ipykernel
  export BASINS_CLI="$PWD/target/release/basins"
  "$venv/bin/python" -m pytest python/tests -q
  "$venv/bin/python" scripts/notebook.py examples/basins.ipynb target/notebook
}

case "${1:-}" in
  test) test ;;
  *) echo "usage: scripts/python.sh test [VENV]" >&2; exit 2 ;;
esac
