#!/usr/bin/env bash
# Scale benchmark of the cluster path: depth maps, fusion and meshing of synthetic scenes of growing
# size, in one process and on MPI ranks, with the time per view and the peak memory of every process.
#
#   scripts/bench_cluster.sh OUT [VIEWS ...]        (default VIEWS: 100 300 1000)
#
# Each scene is the demo tabletop (igev_synth --kind demo) seen by VIEWS cameras on its ring at
# SIZE pixels. For each scene and each rank count in RANKS it runs `igev_mvs depth` and
# `igev_mvs fuse` (one process for 1, `mpirun -n R --oversubscribe` otherwise), THREADS threads per
# process, ITERS GRU iterations, then `igev_mesh` once in tiles of TILE_POINTS points and once in one
# piece. Peak memory is each process's maximum resident set (/usr/bin/time %M); with several ranks
# the table gives the largest. Every multi-rank run is compared with the one-process run: the depth
# maps and fused.ply byte for byte.
# Writes OUT/cluster_scale.md and OUT/cluster_scale.json; scenes and outputs stay in OUT (a rerun
# reuses rendered scenes and recomputes the runs).
#
# Environment: BIN (default build/bin), RANKS (default "1 2"), THREADS (1), SIZE (160x128), ITERS (8),
# WEIGHTS (default: the shipped model), TILE_POINTS (200000), MPIRUN (mpirun).
set -euo pipefail
OUT=$(realpath -m "${1:?usage: scripts/bench_cluster.sh OUT [VIEWS ...]}")
shift
VIEWS=("$@")
[ ${#VIEWS[@]} -gt 0 ] || VIEWS=(100 300 1000)
cd "$(dirname "$0")/.."
BIN=$(realpath -m "${BIN:-build/bin}")
RANKS=${RANKS:-"1 2"}
THREADS=${THREADS:-1}
SIZE=${SIZE:-160x128}
ITERS=${ITERS:-8}
TILE_POINTS=${TILE_POINTS:-200000}
MPIRUN=${MPIRUN:-mpirun}
WEIGHTS=${WEIGHTS:-}
width=${SIZE%x*}
height=${SIZE#*x}
# Open MPI refuses to start as root unless told (containers, CI).
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export IGEV_LOG_LEVEL=${IGEV_LOG_LEVEL:-warning}
mkdir -p "$OUT"
weights_args=()
[ -n "$WEIGHTS" ] && weights_args=(--weights "$(realpath "$WEIGHTS")")

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }
# Largest value in the files given (the peak RSS of each process, in KiB).
max_of() { cat "$@" | sort -n | tail -n 1; }

# Runs "$@" on R processes; each writes its peak RSS (KiB) to $RSS_PREFIX.<rank>.
on_procs() {
  local r=$1
  shift
  if [ "$r" = 1 ]; then
    /usr/bin/time -f %M -o "$RSS_PREFIX.0" "$@"
  else
    "$MPIRUN" -n "$r" --oversubscribe --bind-to none \
      sh -c '/usr/bin/time -f %M -o "$0.$OMPI_COMM_WORLD_RANK" "$@"' "$RSS_PREFIX" "$@"
  fi
}

rows=()
for n in "${VIEWS[@]}"; do
  scene=$OUT/scene_$n
  if [ ! -f "$scene/pair.txt" ]; then
    echo "bench_cluster: rendering $n views at $SIZE"
    "$BIN/igev_synth" --kind demo --out "$scene.tmp" --views "$n" --width "$width" --height "$height" >"$OUT/synth_$n.log" 2>&1
    rm -rf "$scene"
    mv "$scene.tmp" "$scene"
  fi
  for r in $RANKS; do
    run=$OUT/run_${n}_r$r
    rm -rf "$run"
    mkdir -p "$run"
    echo "bench_cluster: $n views, $r rank(s), $THREADS thread(s) each"
    RSS_PREFIX=$run/depth.rss
    t0=$(now)
    on_procs "$r" "$BIN/igev_mvs" depth --dtu "$scene" --out "$run" "${weights_args[@]}" --iters "$ITERS" \
      --threads "$THREADS" >"$run/depth.log" 2>&1
    t1=$(now)
    RSS_PREFIX=$run/fuse.rss
    on_procs "$r" "$BIN/igev_mvs" fuse --dtu "$scene" --out "$run" >"$run/fuse.log" 2>&1
    t2=$(now)
    points=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['num_points'])" "$run/fusion_summary.json")
    same=""
    if [ "$r" != 1 ]; then
      ref=$OUT/run_${n}_r1
      same=yes
      if [ -d "$ref" ]; then
        for f in "$ref"/depth_maps/*.pfm "$ref"/fused.ply; do
          cmp -s "$f" "$run/${f#"$ref"/}" || { same=NO; echo "bench_cluster: $run/${f#"$ref"/} differs from $f" >&2; }
        done
      else
        same="(no 1-rank run)"
      fi
    fi
    rows+=("$n $r $(elapsed "$t0" "$t1") $(elapsed "$t1" "$t2") $(max_of "$run"/depth.rss.*) $(max_of "$run"/fuse.rss.*) $points $same")
  done
  # Meshing, in tiles and in one piece, of the one-process cloud (the same cloud on any rank count).
  cloud=$OUT/run_${n}_r$(echo "$RANKS" | awk '{print $1}')/fused.ply
  t0=$(now)
  /usr/bin/time -f %M -o "$OUT/mesh_tiled_$n.rss" "$BIN/igev_mesh" --input "$cloud" --output "$OUT/mesh_tiled_$n.ply" \
    --tile-points "$TILE_POINTS" >"$OUT/mesh_tiled_$n.log" 2>&1
  t1=$(now)
  /usr/bin/time -f %M -o "$OUT/mesh_one_$n.rss" "$BIN/igev_mesh" --input "$cloud" --output "$OUT/mesh_one_$n.ply" \
    >"$OUT/mesh_one_$n.log" 2>&1
  t2=$(now)
  rows+=("mesh $n $(elapsed "$t0" "$t1") $(cat "$OUT/mesh_tiled_$n.rss") $(elapsed "$t1" "$t2") $(cat "$OUT/mesh_one_$n.rss")")
done

python3 - "$OUT" "$THREADS" "$SIZE" "$ITERS" "$TILE_POINTS" "${rows[@]}" <<'EOF'
import json, sys
out, threads, size, iters, tile_points = sys.argv[1:6]
runs, meshes = [], []
for row in sys.argv[6:]:
    f = row.split()
    if f[0] == "mesh":
        meshes.append({"views": int(f[1]), "tiled_s": float(f[2]), "tiled_peak_mib": int(f[3]) / 1024,
                       "one_piece_s": float(f[4]), "one_piece_peak_mib": int(f[5]) / 1024})
    else:
        n, r = int(f[0]), int(f[1])
        runs.append({"views": n, "ranks": r, "depth_s": float(f[2]), "fuse_s": float(f[3]),
                     "depth_peak_mib": int(f[4]) / 1024, "fuse_peak_mib": int(f[5]) / 1024,
                     "points": int(f[6]), "identical_to_one_process": " ".join(f[7:]) or None})
lines = [f"# Cluster scale benchmark ({size} views, {iters} GRU iterations, {threads} thread(s) per process)", "",
         "| views | ranks | depth s | s / view | depth peak MiB / process | fusion s | fusion peak MiB / process | points | same as 1 process |",
         "|---|---|---|---|---|---|---|---|---|"]
for r in runs:
    lines.append(f"| {r['views']} | {r['ranks']} | {r['depth_s']:.1f} | {r['depth_s'] / r['views']:.3f} | "
                 f"{r['depth_peak_mib']:.0f} | {r['fuse_s']:.1f} | {r['fuse_peak_mib']:.0f} | {r['points']:,} | "
                 f"{r['identical_to_one_process'] or '-'} |")
lines += ["", f"Meshing (one process, tiles of {int(tile_points):,} points vs one piece):", "",
          "| views | tiled s | tiled peak MiB | one piece s | one piece peak MiB |", "|---|---|---|---|---|"]
for m in meshes:
    lines.append(f"| {m['views']} | {m['tiled_s']:.1f} | {m['tiled_peak_mib']:.0f} | {m['one_piece_s']:.1f} | "
                 f"{m['one_piece_peak_mib']:.0f} |")
open(f"{out}/cluster_scale.md", "w").write("\n".join(lines) + "\n")
json.dump({"threads_per_process": int(threads), "size": size, "iterations": int(iters), "runs": runs,
           "meshing": meshes}, open(f"{out}/cluster_scale.json", "w"), indent=2)
print("\n".join(lines))
EOF
