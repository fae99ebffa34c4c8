#!/usr/bin/env bash
# Build .venv-bench (gitignored via .venv-*/) for the reference libraries of bench/bench_fuzzy.py
# (scikit-fuzzy, pyfuzzylite) and bench/bench_ik.py (roboticstoolbox-python).
# Uses the machine's python3.11; never touches the main .venv.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null || { echo "error: $PYTHON not found" >&2; exit 1; }
rm -rf .venv-bench
"$PYTHON" -m venv .venv-bench
.venv-bench/bin/pip install --quiet --no-deps -r bench/requirements-bench.txt
.venv-bench/bin/pip check
.venv-bench/bin/python -c "import numpy, skfuzzy, fuzzylite, roboticstoolbox; print('bench venv ok: numpy', numpy.__version__, '| scikit-fuzzy', skfuzzy.__version__, '| pyfuzzylite', fuzzylite.__version__, '| roboticstoolbox-python', roboticstoolbox.__version__)"
