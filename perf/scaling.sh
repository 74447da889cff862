#!/usr/bin/env bash
# Strong and weak scaling of the distributed step (perf/ghost_bench), MPI ranks x OpenMP threads.
#
#   perf/scaling.sh [BUILD_DIR] [OUT_DIR]      (defaults: build, perf/out/scaling)
#
# Every combination of P ranks and T threads with P * T <= CORES (P and T powers of two, plus
# CORES itself when it is not one) runs BUILD_DIR/perf/ghost_bench once:
#   strong: N particles in all (fixed),                 speedup t(1x1) / t(PxT), efficiency / (P T);
#   weak:   N_PER_RANK * P particles (fixed per rank),  efficiency t(1xT) / t(PxT) at the same T.
# Output in OUT_DIR: strong.csv and weak.csv (ghost_bench --csv rows), scaling_results.md (the
# tables), scaling.png (step time and efficiency; skipped with a message without matplotlib), and
# each run's log under logs/.
#
# Env (defaults in brackets):
#   CORES [nproc]  RATIO [10]  N [40000]  N_PER_RANK [20000]  STEPS [50]  REPEATS [5]  WARMUP [10]
#   MODE [multi] (halo: multi | single)  DYNAMICS [free] (free | frozen)  PHI [0.55]
#   RANK_COUNTS, THREAD_COUNTS: explicit lists ("1 2 4") instead of the powers of two; a CUDA
#     build wants THREAD_COUNTS=1 (ranks then share the GPU)
#   MPIRUN [mpirun]  MPIRUN_FLAGS [Open MPI: --oversubscribe --allow-run-as-root --bind-to none]
#   RUN_TIMEOUT seconds per run [900]  PYTHON [/usr/bin/python3, else python3]  BENCH [BUILD/perf/ghost_bench]
#   KIND [both] (strong | weak | both)  SKIP_RUNS [0] (1: only remake the tables and plot from OUT_DIR's csv)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
out=${2:-$here/out/scaling}
bench=${BENCH:-$build/perf/ghost_bench}
cores=${CORES:-$(nproc)}
ratio=${RATIO:-10}
n_strong=${N:-40000}
n_rank=${N_PER_RANK:-20000}
steps=${STEPS:-50}
repeats=${REPEATS:-5}
warmup=${WARMUP:-10}
mode=${MODE:-multi}
dynamics=${DYNAMICS:-free}
phi=${PHI:-0.55}
kind=${KIND:-both}
mpirun=${MPIRUN:-mpirun}
timeout_s=${RUN_TIMEOUT:-900}
python=${PYTHON:-/usr/bin/python3}
[[ -x $python ]] || python=$(command -v python3 || true)
[[ -x $bench ]] || { echo "scaling.sh: $bench not found (cmake --build $build --target ghost_bench)" >&2; exit 1; }
command -v "$mpirun" >/dev/null || { echo "scaling.sh: $mpirun not found" >&2; exit 1; }
if [[ -z ${MPIRUN_FLAGS+x} ]]; then
  if "$mpirun" --version 2>/dev/null | grep -q "Open MPI"; then
    MPIRUN_FLAGS="--oversubscribe --allow-run-as-root --bind-to none"
  else
    MPIRUN_FLAGS=""
  fi
fi

powers_up_to() {  # 1 2 4 ... <= $1, and $1 itself
  local m=$1 v=1 list=""
  while (( v <= m )); do list="$list $v"; v=$((v * 2)); done
  (( (m & (m - 1)) != 0 )) && list="$list $m"
  echo $list
}
rank_counts=${RANK_COUNTS:-$(powers_up_to "$cores")}
thread_counts=${THREAD_COUNTS:-$(powers_up_to "$cores")}

mkdir -p "$out/logs"
[[ ${SKIP_RUNS:-0} == 1 ]] || rm -f "$out/strong.csv" "$out/weak.csv"
echo "== scaling: $cores cores; ranks {$rank_counts} x threads {$thread_counts} with ranks*threads <= $cores"
echo "   ratio $ratio, strong N $n_strong, weak N/rank $n_rank, $repeats x $steps steps (+$warmup warm-up),"
echo "   halo $mode, dynamics $dynamics; $mpirun $MPIRUN_FLAGS; output $out"

# Open MPI: -x hands the thread settings to every rank; other MPIs pass the environment on.
export_flags=()
"$mpirun" --version 2>/dev/null | grep -q "Open MPI" && export_flags=(-x OMP_NUM_THREADS -x OMP_PROC_BIND)

run_one() {  # kind ranks threads particles
  local what=$1 p=$2 t=$3 n=$4
  local log="$out/logs/${what}_p${p}_t${t}.log"
  printf "   %-6s %3d ranks x %2d threads, N %8d ... " "$what" "$p" "$t" "$n"
  local t0=$SECONDS
  # shellcheck disable=SC2086
  if OMP_NUM_THREADS=$t OMP_PROC_BIND=false timeout "$timeout_s" "$mpirun" $MPIRUN_FLAGS ${export_flags[@]+"${export_flags[@]}"} \
       -np "$p" "$bench" --ratios "$ratio" --particles "$n" --steps "$steps" --repeats "$repeats" \
       --warmup "$warmup" --mode "$mode" --dynamics "$dynamics" --phi "$phi" --per-rank 0 \
       --csv "$out/$what.csv" >"$log" 2>&1 </dev/null; then
    echo "$((SECONDS - t0)) s"
  else
    echo "FAILED (see $log)"
  fi
}

for p in $rank_counts; do
  [[ ${SKIP_RUNS:-0} == 1 ]] && break
  for t in $thread_counts; do
    (( p * t <= cores )) || continue
    [[ $kind == weak ]] || run_one strong "$p" "$t" "$n_strong"
    [[ $kind == strong ]] || run_one weak "$p" "$t" $((n_rank * p))
  done
done

if [[ -z $python ]]; then
  echo "scaling.sh: no python3: tables not written; the raw rows are in $out/strong.csv and $out/weak.csv"
  exit 0
fi
"$python" - "$out" "$cores" <<'EOF'
import csv, os, sys
out, cores = sys.argv[1], int(sys.argv[2])

def load(name):
    path = os.path.join(out, name + ".csv")
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [r for r in csv.DictReader(f)]

strong, weak = load("strong"), load("weak")
lines = []
def row(cells):
    lines.append("| " + " | ".join(cells) + " |")

if strong:
    base = {}
    for r in strong:
        if int(r["ranks"]) == 1 and int(r["threads"]) == 1:
            base = r
    t1 = float(base["step_s_median"]) if base else None
    lines.append("### Strong scaling (N = %s, size ratio %s, halo %s, dynamics %s)" %
                 (strong[0]["particles"], strong[0]["ratio"], strong[0]["mode"], strong[0]["dynamics"]))
    lines.append("")
    row(["ranks x threads", "cores used", "grid", "ghosts / rank (mean)", "step ms (median)", "step ms (min-max)",
         "rebuilds", "speedup vs 1x1", "efficiency"])
    row(["---"] * 9)
    for r in sorted(strong, key=lambda r: (int(r["ranks"]) * int(r["threads"]), int(r["ranks"]))):
        p, t, s = int(r["ranks"]), int(r["threads"]), float(r["step_s_median"])
        sp = t1 / s if t1 else float("nan")
        row(["%d x %d" % (p, t), str(p * t), r["grid"], "%.0f" % float(r["ghosts_mean"]), "%.2f" % (1e3 * s),
             "%.2f-%.2f" % (1e3 * float(r["step_s_min"]), 1e3 * float(r["step_s_max"])), r["rebuilds"],
             "%.2f" % sp, "%.2f" % (sp / (p * t))])
    lines.append("")
if weak:
    base = {}
    for r in weak:
        if int(r["ranks"]) == 1:
            base[int(r["threads"])] = float(r["step_s_median"])
    lines.append("### Weak scaling (N = %d per rank, size ratio %s, halo %s, dynamics %s)" %
                 (int(weak[0]["particles"]) // int(weak[0]["ranks"]), weak[0]["ratio"], weak[0]["mode"],
                  weak[0]["dynamics"]))
    lines.append("")
    row(["ranks x threads", "N", "grid", "ghosts / rank (mean)", "step ms (median)", "step ms (min-max)", "rebuilds",
         "efficiency vs 1 x T"])
    row(["---"] * 8)
    for r in sorted(weak, key=lambda r: (int(r["threads"]), int(r["ranks"]))):
        p, t, s = int(r["ranks"]), int(r["threads"]), float(r["step_s_median"])
        e = base[t] / s if t in base else float("nan")
        row(["%d x %d" % (p, t), r["particles"], r["grid"], "%.0f" % float(r["ghosts_mean"]), "%.2f" % (1e3 * s),
             "%.2f-%.2f" % (1e3 * float(r["step_s_min"]), 1e3 * float(r["step_s_max"])), r["rebuilds"], "%.2f" % e])
    lines.append("")
text = "\n".join(lines) + "\n"
with open(os.path.join(out, "scaling_results.md"), "w") as f:
    f.write(text)
print(text)

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except Exception as e:  # noqa: BLE001
    print("scaling.sh: matplotlib not available (%s): no plot" % e)
    sys.exit(0)
from matplotlib.ticker import FuncFormatter
fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
for data, ax, title in ((strong, axes[0], "strong"), (weak, axes[1], "weak")):
    if not data:
        ax.set_visible(False)
        continue
    for t in sorted({int(r["threads"]) for r in data}):
        rs = sorted((r for r in data if int(r["threads"]) == t), key=lambda r: int(r["ranks"]))
        if title == "strong":  # step time against the cores used, one line per threads-per-rank
            ax.plot([int(r["ranks"]) * t for r in rs], [1e3 * float(r["step_s_median"]) for r in rs], "o-",
                    label="%d thread(s) / rank" % t)
        else:  # efficiency against the rank count at the same threads per rank
            b = [float(r["step_s_median"]) for r in rs if int(r["ranks"]) == 1]
            if b:
                ax.plot([int(r["ranks"]) for r in rs], [b[0] / float(r["step_s_median"]) for r in rs], "o-",
                        label="%d thread(s) / rank" % t)
    if title == "strong":
        b = [r for r in data if int(r["ranks"]) == 1 and int(r["threads"]) == 1]
        if b:
            t1 = 1e3 * float(b[0]["step_s_median"])
            cs = sorted({int(r["ranks"]) * int(r["threads"]) for r in data})
            ax.plot(cs, [t1 / c for c in cs], "k--", lw=0.8, label="ideal")
        ax.set_title("strong scaling, N = %s, ratio %s (%d cores)" % (data[0]["particles"], data[0]["ratio"], cores))
        ax.set_xlabel("cores used (ranks x threads)")
        ax.set_ylabel("step time (ms, median)")
        ax.set_yscale("log")
    else:
        ax.set_title("weak scaling, %d per rank, ratio %s (%d cores)" %
                     (int(data[0]["particles"]) // int(data[0]["ranks"]), data[0]["ratio"], cores))
        ax.set_xlabel("MPI ranks")
        ax.set_ylabel("efficiency t(1 x T) / t(P x T)")
        ax.set_ylim(0, 1.2)
        ax.axhline(1.0, color="k", ls="--", lw=0.8)
    ax.set_xscale("log", base=2)
    xs = sorted({int(r["ranks"]) * (int(r["threads"]) if title == "strong" else 1) for r in data})
    ax.set_xticks(xs)
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: "%g" % v))
    ax.xaxis.set_minor_formatter(FuncFormatter(lambda v, _: ""))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
fig.tight_layout()
png = os.path.join(out, "scaling.png")
fig.savefig(png, dpi=120)
print("plot: " + png)
EOF
