#!/usr/bin/env bash
# Trains the default IGEV-MVS model on CPU, resumably: renders the synthetic DTU-layout training and
# held-out sets once (igev_synth skips finished scans), then runs `igev_train mvs --resume auto`, so
# every invocation continues from the last checkpoint in WORK/run_stageN (data/README.md, model card).
#
#   scripts/train_mvs_model.sh WORK [extra igev_train arguments]
#
# The shipped model is two runs (model card):
#   STAGE=1 scripts/train_mvs_model.sh W     # 2,000 steps from scratch, 3 views
#   STAGE=2 scripts/train_mvs_model.sh W     # 1,200 steps from stage 1, 5 views
# Stage 2 started from the float16 export of stage 1's last checkpoint, shipped before it (commit
# e0e3cb5); without INIT, STAGE=2 takes that file from the git history into WORK.
# Stage 1 ran before this script existed and its render seed was not recorded: STAGE=1 renders
# 60 scans of seed 0 with the settings it had (320x256, 16 views, 3 lights, 0-2 backdrop walls), so
# it reproduces the recipe, not the bytes. Stage 2 trains on 100 new scans (seed 2027) that have
# 3 or 4 backdrop walls (--min-walls 3), so most views see a background behind the objects, as real
# photos do, with 5 views (the authors' and the pipeline's setting) instead of 3.
# The runs validate on 4 held-out scans with walls (seed 12346); the model card also evaluates on 4
# open ones (seed 12345). Neither is trained on.
#
# Environment: STAGE (1 or 2, default 2), STEPS (total steps, the one-cycle spans STEPS + 100; default
# 2000 in stage 1, 1200 in stage 2), INIT (start from these weights with a fresh optimiser; default
# in stage 2: stage 1's shipped file, see above; ignored once the run has a checkpoint), SEED (training seed,
# default 666 and 2027), THREADS (default 1; see train_stereo_model.sh on threads and nice), BIN
# (default build/bin).
# Export a checkpoint with `igev_train export --in CKPT --out data/models/igev_mvs.ckpt --fp16`.
set -euo pipefail
WORK=$(realpath -m "${1:?usage: scripts/train_mvs_model.sh WORK [igev_train args]}")
shift
# INIT, like WORK, is relative to the caller's folder (BIN to the repository).
INIT=${INIT:+$(realpath -m "$INIT")}
cd "$(dirname "$0")/.."
BIN=$(realpath -m "${BIN:-build/bin}")
THREADS=${THREADS:-1}
STAGE=${STAGE:-2}
case "$STAGE" in
  1) STEPS=${STEPS:-2000}; SEED=${SEED:-666}; views=3
     scans=(--num-scenes 60 --seed 0); train_set=mvs_open ;;
  2) STEPS=${STEPS:-1200}; SEED=${SEED:-2027}; views=5
     scans=(--num-scenes 100 --seed 2027 --min-walls 3); train_set=mvs_walls ;;
  *) echo "train_mvs_model: STAGE must be 1 or 2, not '$STAGE'" >&2; exit 1 ;;
esac
mkdir -p "$WORK"
if [ "$STAGE" = 2 ] && [ -z "$INIT" ]; then
  INIT=$WORK/mvs_stage1_shipped.ckpt
  if [ ! -f "$INIT" ]; then
    git show e0e3cb5:data/models/igev_mvs.ckpt > "$INIT.tmp" ||
      { echo "train_mvs_model: cannot take stage 1's model from git (commit e0e3cb5); pass INIT" >&2; exit 1; }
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

common=(--kind mvs --width 320 --height 256 --texture-dir "$TEX")
"$BIN/igev_synth" "${common[@]}" --out "$WORK/$train_set" "${scans[@]}" --lights 3
"$BIN/igev_synth" "${common[@]}" --out "$WORK/mvs_val_walls" --num-scenes 4 --seed 12346 --min-walls 3 --lights 1
"$BIN/igev_synth" "${common[@]}" --out "$WORK/mvs_val_open" --num-scenes 4 --seed 12345 --lights 1

"$BIN/igev_train" mvs --data "$WORK/$train_set" --val-data "$WORK/mvs_val_walls" --out "$WORK/run_stage$STAGE" \
  --resume auto --batch 2 --crop 128x160 --views "$views" --iters 8 --val-iters 16 --steps "$STEPS" \
  --checkpoint-every 50 --keep-checkpoints 3 --val-every 300 --val-samples 8 --threads "$THREADS" \
  --seed "$SEED" --log-every 10 "${start[@]}" "$@"
