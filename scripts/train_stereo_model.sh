#!/usr/bin/env bash
# Trains the default IGEV-Stereo model on CPU, resumably: renders the synthetic Scene Flow-layout
# training and held-out sets once (skipped when present), then runs `igev_train stereo --resume auto`,
# so every invocation continues from the last checkpoint in WORK/run_stageN (data/README.md, model card).
#
#   scripts/train_stereo_model.sh WORK [extra igev_train arguments]
#
# The shipped model is the average of "stage 9" and the average of stages 6 and 8 (model card):
#   STEPS=800 scripts/train_stereo_model.sh W                       # stage 1: warm start from the MVS model
#   STAGE=2 INIT=W/run_stage1/checkpoints/step_0000800.ckpt STEPS=900 scripts/train_stereo_model.sh W
#   STAGE=3 INIT=W/run_stage2/checkpoints/step_0000900.ckpt STEPS=900 scripts/train_stereo_model.sh W
#   STAGE=4 INIT=W/run_stage3/checkpoints/step_0000900.ckpt STEPS=1000 scripts/train_stereo_model.sh W
#   STAGE=5 INIT=W/run_stage4/checkpoints/step_0001000.ckpt STEPS=1000 scripts/train_stereo_model.sh W
#   STAGE=6 INIT=W/run_stage5/checkpoints/step_0001000.ckpt STEPS=1000 scripts/train_stereo_model.sh W
#   igev_train export --in W/run_stage6/checkpoints/step_0001000.ckpt --out W/s6.ckpt --fp16
#   STAGE=8 INIT=W/s6.ckpt STEPS=1000 scripts/train_stereo_model.sh W
#   igev_train export --in W/run_stage8/checkpoints/step_0001000.ckpt --out W/s8.ckpt --fp16
#   igev_train average --in W/s6.ckpt W/s8.ckpt --out W/s68.ckpt --fp16          # the file shipped before this one
#   STAGE=8 RUN=run_stage9 INIT=W/s68.ckpt SEED=2041 STEPS=1000 scripts/train_stereo_model.sh W
#   igev_train export --in W/run_stage9/checkpoints/step_0001000.ckpt --out W/s9.ckpt --fp16
#   igev_train average --in W/s68.ckpt W/s9.ckpt --out data/models/igev_stereo.ckpt --fp16
# (stages 2 to 6 started from the float16 export of the checkpoint shipped before them). Stages 7 and 10
# were not shipped, and stage 10's average with the shipped file was 2.9% better on the held-out sets,
# under the 5% bar (each stage's figures: the git history of data/README.md). The next stage
# goes on from that average:
#   igev_train export --in W/run_stage10/checkpoints/step_0001000.ckpt --out W/s10.ckpt --fp16
#   igev_train average --in data/models/igev_stereo.ckpt W/s10.ckpt --out W/s10avg.ckpt --fp16
#   STAGE=8 RUN=run_stage11 INIT=W/s10avg.ckpt SEED=2045 STEPS=1000 scripts/train_stereo_model.sh W
# Each stage trains in its own WORK/run_stageN, so one WORK serves all stages and later stages reuse
# the scenes.
# Stage 2 trains on 100 new scenes (100-199 of the same seed) with up to 3 slanted boards each, from
# INIT with a fresh optimiser and one-cycle; stages 3 to 6 likewise, each on those and 100 more
# (200-299, 300-399, 400-499, then 500-599). To go on from the shipped model, use STAGE=8 with
# RUN=<a new folder>, INIT=data/models/igev_stereo.ckpt and a new SEED, then average with it, or add
# a stage with new scenes (600 and up: add its number to the board stages' case pattern below).
#
# Environment: STEPS (total steps of the one-cycle run, default 20000; the schedule spans STEPS + 100),
# STAGE (1 to 8: which training set, default 1), INIT (start from these weights, fresh optimiser;
# replaces the warm start), SEED (training seed, default 2026, 2028, ..., 2034 in stages 1 to 8),
# RUN (the run folder under WORK, default run_stageN: give another to train a stage again),
# THREADS (default 1: with
# other work on the machine one thread is much faster than two fighting for cores; THREADS=2 stays at
# full speed if the other work runs under `nice -n 19` with `sysctl kernel.sched_autogroup_enabled=0`,
# since with autogroups nice only orders processes started from one terminal), BIN (default
# build/bin), WARM_START (default data/models/igev_mvs.ckpt: the shipped MVS model's feature network,
# hourglass and GRU start the fresh run, which then reached the from-scratch run's step-400 validation
# at step 200; "" = from scratch; ignored once the run has a checkpoint, and when INIT is given). The
# shipped model's stage 1 started from the MVS model of that time, `git show e0e3cb5:data/models/igev_mvs.ckpt`.
# Extra arguments go to igev_train: `--bf16` trains under bfloat16 autocast, 1.6 times the steps an hour of float32
# on an AVX512-BF16 CPU (docs/benchmarks.md); the shipped stereo model trained in float32.
# Export a checkpoint with `igev_train export --in CKPT --out data/models/igev_stereo.ckpt --fp16`.
set -euo pipefail
WORK=$(realpath -m "${1:?usage: scripts/train_stereo_model.sh WORK [igev_train args]}")
shift
# INIT, like WORK, is relative to the caller's folder (BIN and WARM_START to the repository).
INIT=${INIT:+$(realpath -m "$INIT")}
cd "$(dirname "$0")/.."
BIN=$(realpath -m "${BIN:-build/bin}")
STEPS=${STEPS:-20000}
THREADS=${THREADS:-1}
STAGE=${STAGE:-1}
WARM_START=${WARM_START-data/models/igev_mvs.ckpt}
RUN=${RUN:-run_stage$STAGE}
case "$STAGE" in
  1) SEED=${SEED:-2026}; scenes=(--first-scene 0 --num-scenes 100); train_set=stereo_train ;;
  # The board stages: stage 2 renders scenes 100-199 and each later stage grows that set by the next
  # 100 (rendered into the same folder, so one WORK is reused), training on all of them: stage N on
  # scenes 100 to 100 * N - 1, default seed 2026 + N.
  2|3|4|5|6) SEED=${SEED:-$((2026 + STAGE))}
           scenes=(--first-scene 100 --num-scenes $((100 * (STAGE - 1))) --slanted-planes 3); train_set=stereo_boards ;;
  # Stage 7 trains on 200 fresh board scenes (600-799) alone, in their own folder: they come from the
  # same generator as 100-599, so they serve as well and a new machine need not render those again.
  7) SEED=${SEED:-2033}; scenes=(--first-scene 600 --num-scenes 200 --slanted-planes 3); train_set=stereo_boards_600 ;;
  # Stage 8 goes back to the growing set: all board scenes, 100-799 (3,500 pairs), in the board
  # stages' folder. Where stage 7 has run, hard links of its scenes and their done-markers
  # (cp -al) spare rendering them again.
  8) SEED=${SEED:-2034}; scenes=(--first-scene 100 --num-scenes 700 --slanted-planes 3); train_set=stereo_boards ;;
  *) echo "train_stereo_model: STAGE must be 1 to 8, not '$STAGE'" >&2; exit 1 ;;
esac
start=()
if [ -n "$INIT" ]; then
  [ -f "$INIT" ] || { echo "train_stereo_model: INIT file $INIT does not exist" >&2; exit 1; }
  start=(--init-weights "$INIT")
elif [ -n "$WARM_START" ]; then
  start=(--warm-start "$WARM_START")
fi
mkdir -p "$WORK"

# The texture bank (scripts/lib/texture_bank.sh).
# shellcheck source=scripts/lib/texture_bank.sh
. scripts/lib/texture_bank.sh
TEX=$WORK/textures
make_texture_bank "$TEX"

# igev_synth skips scenes that are already finished, so an interrupted render also resumes.
"$BIN/igev_synth" --kind stereo --out "$WORK/$train_set" "${scenes[@]}" --frames 5 --seed 2026 \
  --min-max-disparity 40 --max-max-disparity 160 --texture-dir "$TEX"
"$BIN/igev_synth" --kind stereo --out "$WORK/stereo_val" --split TEST --num-scenes 4 --frames 4 --seed 12345 \
  --min-max-disparity 40 --max-max-disparity 160 --texture-dir "$TEX"
# The wide held-out set for choosing between finished models (model card): 40 board scenes, one frame
# each, so that one scene's bad pixels weigh less than in the 4 scenes of stereo_val. Not used in training.
"$BIN/igev_synth" --kind stereo --out "$WORK/stereo_val_wide" --split TEST --num-scenes 40 --frames 1 --seed 12347 \
  --slanted-planes 3 --min-max-disparity 40 --max-max-disparity 160 --texture-dir "$TEX"

"$BIN/igev_train" stereo --data "$WORK/$train_set" --val-data "$WORK/stereo_val" --out "$WORK/$RUN" \
  --resume auto --batch 2 --crop 160x320 --iters 6 --val-iters 16 --steps "$STEPS" \
  --checkpoint-every 50 --keep-checkpoints 3 --val-every 250 --val-samples 8 --threads "$THREADS" \
  --seed "$SEED" --log-every 10 "${start[@]}" "$@"
