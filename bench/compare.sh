#!/usr/bin/env bash
# Side-by-side throughput of polywall and SPlisHSPlasH (WCSPH) on the peer's dam break.
#
#   bash bench/compare.sh                 # 27k and 157k particles, 1 and 2 threads, 2 rounds
#   SIZES=small THREADS=1 ROUNDS=3 bash bench/compare.sh
#   BH=1 bash bench/compare.sh            # peer boundary: 0 Akinci particles (default, its
#                                         # fastest at 27k), 1 density map, 2 volume map (maps
#                                         # take minutes to build on a first run)
#   MODE=tts bash bench/compare.sh        # time to solution: 1 s of the dam break with CFL
#                                         # steps, polywall DFSPH against the peer's DFSPH with
#                                         # volume maps and boundary particles (BH_TTS="2 0");
#                                         # TABLE_ONLY=1 reprints the table of the last runs
#   CFL=0.4 MODE=tts bash bench/compare.sh  # both at another step rule: polywall --cfl 0.4,
#                                         # the peer's scene with cflFactor = CFL / 0.4 (its
#                                         # default 0.5 is polywall's cfl 0.2)
#
# The machine may be shared, so the two programs are run alternately (polywall, peer,
# polywall, peer, ...) with the same warm-up and timed windows as the peer's run_all.sh, both
# timed by the median step, and /proc/loadavg is printed with every run. The peer script is
# copied from PEERS_SRC (default ../shared/peers next to the repository) to target/peers, where
# it creates its own venv with pysplishsplash on first use. Raw JSON: target/compare/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
SIZES="${SIZES:-small large}"
THREADS="${THREADS:-1 2}"
ROUNDS="${ROUNDS:-2}"
BH="${BH:-0}"
PEERS_SRC="${PEERS_SRC:-$ROOT/../shared/peers}"
PEERS="$ROOT/target/peers"
OUT="$ROOT/target/compare"

cargo build --release --locked --quiet
POLYWALL="$ROOT/target/release/polywall"

if [ ! -d "$PEERS/splishsplash" ]; then
  [ -d "$PEERS_SRC/splishsplash" ] || { echo "peer scripts not found in $PEERS_SRC (set PEERS_SRC)" >&2; exit 1; }
  mkdir -p "$PEERS" && cp -r "$PEERS_SRC/splishsplash" "$PEERS/" && chmod -R u+w "$PEERS"
fi
PY="$PEERS/.venv/bin/python"
if ! "$PY" -c 'import importlib.metadata as m, sys; sys.exit(m.version("pySPlisHSPlasH") != "2.19.0")' 2>/dev/null; then
  echo "== creating $PEERS/.venv (pysplishsplash 2.19.0, numpy)"
  python3 -m venv "$PEERS/.venv"
  "$PEERS/.venv/bin/pip" install -q "pysplishsplash==2.19.0" numpy
fi
# The wheel's bundled libGLdispatch clashes with the system libGL on Debian (see the peer's
# run_all.sh): preload the system copy when a plain import fails.
if ! ( "$PY" -c 'import pysplishsplash' || exit 1 ) >/dev/null 2>&1; then
  for c in /lib/x86_64-linux-gnu/libGLdispatch.so.0 /usr/lib/x86_64-linux-gnu/libGLdispatch.so.0; do
    [ -e "$c" ] && export LD_PRELOAD="$c" && break
  done
  "$PY" -c 'import pysplishsplash' >/dev/null 2>&1 || { echo "cannot import pysplishsplash (apt-get install libgl1)" >&2; exit 1; }
fi
export OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
(cd "$PEERS/splishsplash" && "$PY" make_scenes.py >/dev/null)
mkdir -p "$OUT"

if [ "${MODE:-steps}" = tts ] && [ -z "${TABLE_ONLY:-}" ]; then
  # 1 s with CFL steps: polywall bench --time-to-solution against the peer's `series` runs of
  # its scenes db_<size>_dfsph_bh<B>_cfl (run_all.sh's ONLY=tts), alternated
  BH="${BH_TTS:-2 0}"
  for size in $SIZES; do
    case "$size" in small) n=27000 ;; large) n=157464 ;; *) echo "unknown size $size" >&2; exit 1 ;; esac
    for b in $BH; do
      if [ -n "${CFL:-}" ]; then
        # the peer's CFL scene at cflFactor = CFL / 0.4, listed in its index as its own scene
        (cd "$PEERS/splishsplash/scenes" && "$PY" - "db_${size}_dfsph_bh${b}_cfl" "$CFL" <<'PYEOF'
import json, sys
base, cfl = sys.argv[1], float(sys.argv[2])
scene = json.load(open(base + ".json"))
scene["Configuration"]["cflFactor"] = cfl / 0.4
json.dump(scene, open(f"{base}_x{sys.argv[2]}.json", "w"), indent=1)
index = json.load(open("index.json"))
index[f"{base}_x{sys.argv[2]}"] = index[base]
json.dump(index, open("index.json", "w"), indent=1)
PYEOF
        )
      fi
      (cd "$PEERS/splishsplash" && OMP_NUM_THREADS=1 "$PY" sph_run.py prepare "db_${size}_dfsph_bh${b}_cfl${CFL:+_x$CFL}" \
        --out "$OUT/peer_prepare_${size}_bh$b.json" >/dev/null 2>&1) || { echo "peer prepare failed" >&2; exit 1; }
    done
    for thr in $THREADS; do
      for round in $(seq 1 "$ROUNDS"); do
        tag="${size}_t${thr}_r${round}${CFL:+_cfl$CFL}"
        echo "-- polywall tts $tag  load $(cut -d' ' -f1-3 /proc/loadavg)"
        "$POLYWALL" bench --time-to-solution --particles "$n" --threads "$thr" ${CFL:+--cfl "$CFL"} \
          --json >"$OUT/tts_polywall_$tag.json"
        for b in $BH; do
          echo "-- peer tts bh$b $tag  load $(cut -d' ' -f1-3 /proc/loadavg)"
          (cd "$PEERS/splishsplash" && OMP_NUM_THREADS="$thr" "$PY" sph_run.py series \
            "db_${size}_dfsph_bh${b}_cfl${CFL:+_x$CFL}" --t-end 1.0 --out "$OUT/tts_peer_bh${b}_$tag.json" \
            >"$OUT/tts_peer_bh${b}_$tag.log" 2>&1) || { echo "peer run failed: $OUT/tts_peer_bh${b}_$tag.log" >&2; exit 1; }
        done
      done
    done
  done
fi
if [ "${MODE:-steps}" = tts ]; then
  BH="${BH_TTS:-2 0}"
  "$PY" - "$OUT" "$SIZES" "$THREADS" "$ROUNDS" "$BH" "${CFL:-}" <<'PYEOF'
import json, sys
out, sizes, threads, rounds, bhs = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), int(sys.argv[4]), sys.argv[5].split()
suffix = f"_cfl{sys.argv[6]}" if sys.argv[6] else ""
if suffix:
    print(f"\nstep rule: polywall cfl {sys.argv[6]}, the peer's cflFactor {float(sys.argv[6]) / 0.4:g}")
name = {"0": "SPlisHSPlasH DFSPH + boundary particles", "1": "SPlisHSPlasH DFSPH + density maps", "2": "SPlisHSPlasH DFSPH + volume maps"}
print("\nmean compression: time average of the mean max(rho/rho0 - 1, 0) (polywall: 60 Hz samples; peer: every 50 steps)")
print("CPU s: polywall's process CPU time; the peer's wall time times the cores its process had (its load meter)")
print("\n| size | threads | round | run | wall s | CPU s | steps | mean density iterations | mean compression | max density error | load |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for s in sizes:
    for t in threads:
        for r in range(1, rounds + 1):
            tag = f"{s}_t{t}_r{r}{suffix}"
            o = json.load(open(f"{out}/tts_polywall_{tag}.json"))
            print(f"| {s} ({o['particles']}) | {t} | {r} | polywall DFSPH | {o['wall_seconds']:.1f} | {o['cpu_seconds']:.1f} | {o['steps']} | {o['mean_density_iterations']:.2f} | "
                  f"{100 * o['mean_compression']:.4f} % | {100 * o['max_density_error']:.2f} % | loadavg {o['load_average'].split()[0]} |")
            for b in bhs:
                p = json.load(open(f"{out}/tts_peer_bh{b}_{tag}.json"))
                series = p["series_t_vmax_vrms_meanabsrhoerr_maxrhoerr_meancompression"]
                mean_c = sum(x[5] for x in series) / len(series)
                max_e = max(x[4] for x in series)
                load = p.get("load") or {}
                own = load.get("own_cores", float("nan"))
                print(f"| {s} ({p.get('fluid_particles')}) | {t} | {r} | {name[b]} | {p['run_wall_s']:.1f} | {p['run_wall_s'] * own:.1f} | {p['steps_done']} | "
                      f"{p.get('dfsph_iterations_mean', float('nan')):.2f} | {100 * mean_c:.4f} % | {100 * max_e:.2f} % | own cores {own:.2f}, others {load.get('foreign_cores', float('nan')):.2f} |")
PYEOF
  exit 0
fi

# size -> particles, dt, warm-up steps, timed steps (the peer's make_scenes.py / run_all.sh)
params() {
  case "$1" in
    small) echo "27000 0.0005 50 150" ;;
    large) echo "157464 0.0003 20 60" ;;
    *) echo "unknown size $1 (small, large)" >&2; exit 1 ;;
  esac
}

for size in $SIZES; do
  read -r n dt warm steps <<<"$(params "$size")"
  for thr in $THREADS; do
    for round in $(seq 1 "$ROUNDS"); do
      tag="${size}_t${thr}_r${round}"
      echo "-- polywall $tag  load $(cut -d' ' -f1-3 /proc/loadavg)"
      "$POLYWALL" bench --particles "$n" --dt "$dt" --warmup "$warm" --steps "$steps" \
        --threads "$thr" --json >"$OUT/polywall_$tag.json"
      echo "-- peer     $tag  load $(cut -d' ' -f1-3 /proc/loadavg)"
      (cd "$PEERS/splishsplash" && OMP_NUM_THREADS="$thr" "$PY" sph_run.py bench \
        "db_${size}_wcsph_bh${BH}" --out "$OUT/peer_$tag.json" --warmup "$warm" --steps "$steps" \
        >"$OUT/peer_$tag.log" 2>&1) || { echo "peer run failed: $OUT/peer_$tag.log" >&2; exit 1; }
    done
  done
done

"$PY" - "$OUT" "$SIZES" "$THREADS" "$ROUNDS" <<'PYEOF'
import json, statistics, sys
out, sizes, threads, rounds = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), int(sys.argv[4])
print("\nparticle-steps/s = particles / median step (wall clock); CPU ratio = peer CPU s per step / ours")
print("\n| size | threads | polywall particle-steps/s | SPlisHSPlasH particle-steps/s | ratio | CPU ratio | loadavg (1 min) at each run |")
print("|---|---|---|---|---|---|---|")
for s in sizes:
    for t in threads:
        ours, peer, cpu, loads = [], [], [], []
        for r in range(1, rounds + 1):
            tag = f"{s}_t{t}_r{r}"
            o = json.load(open(f"{out}/polywall_{tag}.json"))
            p = json.load(open(f"{out}/peer_{tag}.json"))
            ours.append(o["particle_steps_per_second"])
            peer.append(p["particle_steps_per_s"])
            cpu.append(p["step_cpu_median_s"] / o["cpu_seconds_per_step"])
            loads.append(o["load_average"].split()[0])
        a, b = statistics.median(ours), statistics.median(peer)
        c = statistics.median(cpu)
        print(f"| {s} ({o['particles']}) | {t} | {a:.3e} | {b:.3e} | {a / b:.2f} | {c:.2f} | {', '.join(loads)} |")
PYEOF
