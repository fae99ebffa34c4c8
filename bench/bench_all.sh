#!/usr/bin/env bash
# The full performance table (issue 7): every benchmark in one go, so all figures come from one machine
# state, then a Markdown table of the headline figures against their goals (for the README).
#   bash bench/bench_all.sh           full length (about 13 minutes, plus 2.5 for bench_memory and 2 for bench_bag_size; realtime runs of 60 s at 500 Hz and 1 kHz, normal and SCHED_FIFO 50)
#   bash bench/bench_all.sh --quick   the few-second versions (checks that everything runs)
# Each benchmark's own tables go to results/bench/<name>.txt; the table to results/bench/summary.md.
# The reference libraries (scikit-fuzzy, pyfuzzylite, roboticstoolbox) need .venv-bench: bench/setup_bench_venv.sh.
set -eo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh  # (before set -u: the colcon setup scripts read unset variables)
set -u
quick=()
graph=(--realtime-duration 60 --realtime-priority 50)
whole=(--whole-path)
if [ "${1:-}" = "--quick" ]; then quick=(--quick); graph=(); whole=(); fi
out=results/bench
mkdir -p "$out"
summary="$out/summary.jsonl"
: > "$summary"
failed=()
run() {  # name, then the command; its output is shown and kept in results/bench/<name>.txt
  local name=$1; shift
  echo "== $name: $*"
  "$@" 2>&1 | tee "$out/$name.txt" || failed+=("$name")
}
run bench_fuzzy python bench/bench_fuzzy.py --json
python bench/benchlib.py --fuzzy "$out/bench_fuzzy.txt" "$summary" || failed+=(bench_fuzzy)
run bench_ik python bench/bench_ik.py "${quick[@]}" "${whole[@]}" --summary "$summary"
run bench_planner python bench/bench_planner.py "${quick[@]}" --summary "$summary"
run bench_sim python bench/bench_sim.py "${quick[@]}" --summary "$summary"
run bench_graph python bench/bench_graph.py "${quick[@]}" "${graph[@]}" --summary "$summary"
run bench_compare python bench/bench_compare.py "${quick[@]}" --summary "$summary"
run bench_memory python bench/bench_memory.py "${quick[@]}" --summary "$summary"
run bench_bag_size python bench/bench_bag_size.py "${quick[@]}" --summary "$summary"
run bench_cutting python bench/bench_cutting.py
{
  echo "Performance figures: \`bash bench/bench_all.sh ${quick[*]}\` on $(date -u +%Y-%m-%d), $(nproc) cores,"
  echo "load average $(cut -d' ' -f1-3 /proc/loadavg) at the end. Medians of repeated runs; see results/bench/*.txt."
  echo
  python bench/benchlib.py "$summary"
} > "$out/summary.md"
echo
cat "$out/summary.md"
if [ ${#failed[@]} -gt 0 ]; then echo "failed: ${failed[*]} (see results/bench/<name>.txt)" >&2; exit 1; fi
