#!/usr/bin/env bash
# README command 1: install dependencies, build, and run the main job on the embedded demo:
#   a synthetic scene (rendered by igev_synth, textures rich enough for SIFT) -> real COLMAP (CPU)
#   -> IGEV-MVS depth maps (the shipped default model) -> fusion -> Poisson mesh,
# then aligns the result to the ground-truth cameras (igev_align), reports the camera errors and
# scores the cloud against the true surface (igev_eval_cloud).
# OUT (default out/demo) is the output folder; a rerun resumes where the last one stopped.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install_deps.sh
./scripts/build.sh
BIN=build/bin
OUT=${OUT:-out/demo}
mkdir -p "$OUT"

if [ ! -f "$OUT/scene/README.txt" ]; then
  "$BIN/igev_synth" --kind demo --out "$OUT/scene"
fi

WEIGHTS_ARGS=()
if [ -n "${WEIGHTS:-}" ]; then
  WEIGHTS_ARGS=(--weights "$WEIGHTS")
elif [ ! -f data/models/igev_mvs.ckpt ]; then
  # No trained default model is shipped yet (the training issue delivers it). Run the whole path
  # with the fixture's seeded random weights so every stage is exercised, and say so loudly.
  FIXTURE=${IGEV_SHARED_DIR:-../shared}/fixtures/igev_mvs/weights.ckpt
  if [ -f "$FIXTURE" ]; then
    echo "run_demo: WARNING: no shipped default model (data/models/igev_mvs.ckpt) yet; using the fixture's"
    echo "run_demo: RANDOM weights $FIXTURE: every stage runs, but the depth maps are meaningless."
    WEIGHTS_ARGS=(--weights "$FIXTURE")
  else
    echo "run_demo: no default model in data/models and no WEIGHTS=<checkpoint> given" >&2
    exit 1
  fi
fi
"$BIN/igev_mvs" run --images "$OUT/scene/images" --workspace "$OUT/workspace" \
  --max-image-size "${MAX_IMAGE_SIZE:-640}" --iters "${ITERS:-16}" "${WEIGHTS_ARGS[@]}"

# Accuracy against the ground truth: the fused cloud is in COLMAP's frame, so align it first
# (Sim(3) from the camera centres, igev_align), then compare with the true surface samples.
"$BIN/igev_align" --model "$OUT/workspace/sparse" --reference "$OUT/scene/cams" --reference-format mvsnet \
  --apply-to "$OUT/workspace/fused.ply" --out "$OUT/aligned" --no-model-output \
  || echo "run_demo: WARNING: alignment to the ground-truth cameras failed (see above)"
# Precision / recall / F-score of the aligned cloud against the true surface samples (thresholds in
# scene units: the object cluster's radius is about 1.3; COLMAP's camera centres are off by about
# 0.0025 after alignment, which is part of what 0.01 shows).
if [ -f "$OUT/aligned/fused_aligned.ply" ]; then
  "$BIN/igev_eval_cloud" --pred "$OUT/aligned/fused_aligned.ply" --gt "$OUT/scene/gt_points.ply" \
    --threshold 0.01,0.02,0.05 --resolution 0.005 --out "$OUT/aligned" \
    || echo "run_demo: WARNING: the cloud evaluation failed (see above)"
fi
# The report page again, now with the alignment and the cloud evaluation (igev_mvs run wrote it
# without them): the cloud in its error colours, the tables.
"$BIN/igev_mvs" report --workspace "$OUT/workspace" --aligned "$OUT/aligned" \
  || echo "run_demo: WARNING: the report page could not be written (see above)"

echo
echo "run_demo: done. Outputs:"
echo "  $OUT/scene/                      the demo images and their ground truth"
echo "  $OUT/workspace/sparse/           COLMAP model (undistorted), images/ beside it"
echo "  $OUT/workspace/depth_maps/       IGEV-MVS depth maps (PFM), previews/ as PNG"
echo "  $OUT/workspace/fused.ply         fused coloured point cloud"
echo "  $OUT/workspace/meshed-poisson.ply  mesh (also .obj)"
echo "  $OUT/aligned/                    the cloud in the ground-truth frame, alignment report and"
echo "                                   cloud_eval.md/.json (precision, recall, F-score against the truth),"
echo "                                   pred_error.ply / gt_error.ply (white to red at 0.05 scene units)"
echo "  $OUT/workspace/report.html       open it in a browser: the cloud, mesh, cameras, every view and figure"
