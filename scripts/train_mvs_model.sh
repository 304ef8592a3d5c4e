#!/usr/bin/env bash
# Trains the default IGEV-MVS model on CPU, resumably: renders the synthetic DTU-layout training and
# held-out sets once (igev_synth skips finished scans), then runs `igev_train mvs --resume auto`, so
# every invocation continues from the last checkpoint in WORK/run_stageN (data/README.md, model card).
#
#   scripts/train_mvs_model.sh WORK [extra igev_train arguments]
#
# The shipped model is five runs (model card), each from the float16 export of the one before:
#   STAGE=1 scripts/train_mvs_model.sh W     # 2,000 steps from scratch, 3 views
#   STAGE=2 scripts/train_mvs_model.sh W     # 1,200 steps from stage 1, 5 views
#   STAGE=3 THREADS=1 scripts/train_mvs_model.sh W   # 700 steps from stage 2, rows of cameras, stereo layers
#   STAGE=4 scripts/train_mvs_model.sh W     # 1,500 steps from stage 3, more photographs, more rows
#   STAGE=6 scripts/train_mvs_model.sh W     # 1,500 steps from stage 4 in bfloat16, the wide texture bank
#   build/bin/igev_train export --in W/run_stage6/checkpoints/step_0001500.ckpt --out data/models/igev_mvs.ckpt --fp16 \
#     --input-scale 1.5      # the working size x 1.5 when no --scale is given (model card)
# STAGE=5 (1,000 steps from stage 4's file on 300 new scans whose textures are all photographs) is a
# measured continuation, not shipped (docs/benchmarks.md: it gains on held-out synthetic scans, not on
# tsukuba), and so is STAGE=7 (1,200 steps from the shipped file on 240 more wide-bank scans).
# STAGE=6 renders its 300 scans from the wide bank of scripts/lib/texture_bank.sh (211 images).
# Without INIT, STAGE=2 takes stage 1's file from the git history into WORK (commit e0e3cb5),
# STAGE=3 stage 2's (commit 85c6cd7), STAGE=4 stage 3's (commit ced4094), STAGES 5 and 6 stage 4's (commit d761942)
# and STAGE=7 stage 6's (commit 74c7223).
# Stage 1 ran before this script existed and its render seed was not recorded: STAGE=1 renders
# 60 scans of seed 0 with the settings it had (320x256, 16 views, 3 lights, 0-2 backdrop walls), so
# it reproduces the recipe, not the bytes. Stage 2 trains on 100 new scans (seed 2027) that have
# 3 or 4 backdrop walls (--min-walls 3), so most views see a background behind the objects, as real
# photos do, with 5 views (the authors' and the pipeline's setting) instead of 3.
# Stage 3 trains on 200 new walled scans (seed 2050), 126 of them seen from a row of cameras along a
# line (--linear-rigs 0.6: 2-24 px a view step, pair files nearest views first), the others from the
# ring; it copies the matching layers (487 tensors) of the shipped stereo model over stage 2's weights
# (--warm-start) and widens each sample's depth range by up to half its span (--range-widening 0.5).
# Stage 4 renders 200 more walled scans (seed 2060), 80% of them rows (--linear-rigs 0.8) and 80%
# of the textures photographs (--photo-probability 0.8, against 0.5 before), and trains on them from
# stage 3's file at peak lr 1e-4 with the range widening of stage 3. Stage 5 does the same from
# stage 4's file on 300 new walled scans (seed 2070) whose textures are all photographs (--photo-probability 1);
# stage 6 from stage 4's file on 300 new walled scans (seed 2080, 90% photographs of the wide bank) in bfloat16;
# stage 7 from the five-run file (commit 74c7223) on 240 more scans of that kind (seed 2090).
# Stages 1 and 2 validate on 4 held-out scans with walls (seed 12346), stages 3 to 6 on 4 held-out rows
# (seed 12347); the model card also evaluates on 4 open ones (seed 12345). None is trained on.
#
# Environment: STAGE (1-7, default 4), STEPS (total steps, the one-cycle spans STEPS + 100;
# default 2000, 1200, 700, 1500, 1000, 1500 and 1200), INIT (start from these weights with a fresh optimiser; default in
# stages 2 to 7: the file named above; ignored once the run has a checkpoint),
# SEED (training seed, default 666, 2027, 2052, 2061, 2071, 2081 and 2091), THREADS (default 1; the shipped stage 3 ran with 2;
# see train_stereo_model.sh on threads and nice), BIN (default build/bin).
# Export a checkpoint with `igev_train export --in CKPT --out data/models/igev_mvs.ckpt --fp16 --input-scale 1.5`.
set -euo pipefail
WORK=$(realpath -m "${1:?usage: scripts/train_mvs_model.sh WORK [igev_train args]}")
shift
# INIT, like WORK, is relative to the caller's folder (BIN to the repository).
INIT=${INIT:+$(realpath -m "$INIT")}
cd "$(dirname "$0")/.."
BIN=$(realpath -m "${BIN:-build/bin}")
THREADS=${THREADS:-1}
STAGE=${STAGE:-4}
case "$STAGE" in
  1) STEPS=${STEPS:-2000}; SEED=${SEED:-666}; views=3
     scans=(--num-scenes 60 --seed 0); train_set=mvs_open ;;
  2) STEPS=${STEPS:-1200}; SEED=${SEED:-2027}; views=5
     scans=(--num-scenes 100 --seed 2027 --min-walls 3); train_set=mvs_walls ;;
  3) STEPS=${STEPS:-700}; SEED=${SEED:-2052}; views=5
     scans=(--num-scenes 200 --seed 2050 --min-walls 3 --linear-rigs 0.6); train_set=mvs_rows ;;
  4) STEPS=${STEPS:-1500}; SEED=${SEED:-2061}; views=5
     scans=(--num-scenes 200 --seed 2060 --min-walls 3 --linear-rigs 0.8 --photo-probability 0.8); train_set=mvs_photo ;;
  5) STEPS=${STEPS:-1000}; SEED=${SEED:-2071}; views=5
     scans=(--num-scenes 300 --seed 2070 --min-walls 3 --linear-rigs 0.8 --photo-probability 1); train_set=mvs_photo2 ;;
  6) STEPS=${STEPS:-1500}; SEED=${SEED:-2081}; views=5
     scans=(--num-scenes 300 --seed 2080 --min-walls 3 --linear-rigs 0.8 --photo-probability 0.9); train_set=mvs_wide ;;
  7) STEPS=${STEPS:-1200}; SEED=${SEED:-2091}; views=5
     scans=(--num-scenes 240 --seed 2090 --min-walls 3 --linear-rigs 0.8 --photo-probability 0.9); train_set=mvs_wide2 ;;
  *) echo "train_mvs_model: STAGE must be 1 to 7, not '$STAGE'" >&2; exit 1 ;;
esac
val_set=mvs_val_walls
stage_args=()
if [ "$STAGE" = 3 ]; then
  val_set=mvs_val_rows
  stage_args=(--range-widening 0.5 --warm-start "$(realpath data/models/igev_stereo.ckpt)")
elif [ "$STAGE" -ge 4 ]; then
  val_set=mvs_val_rows
  stage_args=(--range-widening 0.5 --lr 1e-4)
  if [ "$STAGE" -ge 6 ]; then stage_args+=(--bf16); fi
fi
mkdir -p "$WORK"
if [ "$STAGE" != 1 ] && [ -z "$INIT" ]; then
  prev=$((STAGE - 1))
  case "$STAGE" in 2) commit=e0e3cb5 ;; 3) commit=85c6cd7 ;; 4) commit=ced4094 ;; 7) commit=74c7223; prev=6 ;;
    *) commit=d761942; prev=4 ;; esac
  INIT=$WORK/mvs_stage${prev}_shipped.ckpt
  if [ ! -f "$INIT" ]; then
    git show "$commit:data/models/igev_mvs.ckpt" > "$INIT.tmp" ||
      { echo "train_mvs_model: cannot take stage $prev's model from git (commit $commit); pass INIT" >&2; exit 1; }
    mv "$INIT.tmp" "$INIT"
  fi
fi
start=()
if [ -n "$INIT" ]; then
  [ -f "$INIT" ] || { echo "train_mvs_model: INIT file $INIT does not exist" >&2; exit 1; }
  start=(--init-weights "$INIT")
fi

# The texture bank (scripts/lib/texture_bank.sh).
# shellcheck source=scripts/lib/texture_bank.sh
. scripts/lib/texture_bank.sh
TEX=$WORK/textures
make_texture_bank "$TEX"
train_tex=$TEX
if [ "$STAGE" -ge 6 ]; then
  train_tex=$WORK/textures_wide
  make_wide_texture_bank "$train_tex"
fi

render=(--kind mvs --width 320 --height 256)
common=("${render[@]}" --texture-dir "$TEX")
"$BIN/igev_synth" "${render[@]}" --texture-dir "$train_tex" --out "$WORK/$train_set" "${scans[@]}" --lights 3
"$BIN/igev_synth" "${common[@]}" --out "$WORK/mvs_val_walls" --num-scenes 4 --seed 12346 --min-walls 3 --lights 1
"$BIN/igev_synth" "${common[@]}" --out "$WORK/mvs_val_open" --num-scenes 4 --seed 12345 --lights 1
"$BIN/igev_synth" "${common[@]}" --out "$WORK/mvs_val_rows" --num-scenes 4 --seed 12347 --min-walls 3 --linear-rigs 1 --lights 1

"$BIN/igev_train" mvs --data "$WORK/$train_set" --val-data "$WORK/$val_set" --out "$WORK/run_stage$STAGE" \
  --resume auto --batch 2 --crop 128x160 --views "$views" --iters 8 --val-iters 16 --steps "$STEPS" \
  --checkpoint-every 50 --keep-checkpoints 3 --val-every 300 --val-samples 8 --threads "$THREADS" \
  --seed "$SEED" --log-every 10 "${start[@]}" "${stage_args[@]}" "$@"
