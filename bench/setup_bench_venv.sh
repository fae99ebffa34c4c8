#!/usr/bin/env bash
# Build .venv-bench (gitignored via .venv-*/) for bench/bench_fuzzy.py's reference libraries.
# Uses the machine's python3.11; never touches the main .venv.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null || { echo "error: $PYTHON not found" >&2; exit 1; }
rm -rf .venv-bench
"$PYTHON" -m venv .venv-bench
.venv-bench/bin/pip install --quiet --no-deps -r bench/requirements-bench.txt
.venv-bench/bin/pip check
.venv-bench/bin/python -c "import numpy, skfuzzy, fuzzylite; print('bench venv ok: numpy', numpy.__version__, '| scikit-fuzzy', skfuzzy.__version__, '| pyfuzzylite', fuzzylite.__version__)"
