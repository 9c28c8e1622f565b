#!/usr/bin/env bash
# Reproduces docs/results.md: record demonstrations, train every method variant on every task,
# evaluate each closed loop in the simulator, and write the table + plot.
#   bash scripts/benchmark.sh            (roughly 7-8 h on 2 CPU cores: 4 h camera policies,
#                                         1.5 h the DDS table of every camera method)
# Finished steps are skipped on a re-run (delete out/bench to start over).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
OUT=${OUT:-out/bench}
EPISODES=${EPISODES:-50}
STEPS=${STEPS:-3000}
IMAGE_DEMOS=${IMAGE_DEMOS:-400}              # camera demonstrations per task
# CAMERA_STEPS: training steps of every camera policy (default: reach 5000, others 8000)
IMAGE_TASKS=${IMAGE_TASKS:-reach pick_lift bimodal}
TRAIN_VARIANTS="sfp_state sfp_action sfp_k0 sfp_latent dp_ddpm flow_chunk regression"
EVAL_VARIANTS="sfp_state sfp_action sfp_k0 sfp_latent dp_ddpm dp_ddim flow_chunk regression"
IMAGE_TRAIN="sfp_state sfp_action dp_ddpm flow_chunk regression"
IMAGE_EVAL="sfp_state sfp_action dp_ddpm dp_ddim flow_chunk regression"
DDS_RATES=${DDS_RATES:-10 100}             # policy_node's control rates of the DDS table
exe() { "$ROOT/install/sfp_ros/lib/sfp_ros/$1" "${@:2}"; }

for task in reach pick_lift bimodal; do
  [ -d "data/state/$task" ] || exe collect --task "$task" --episodes 100 --width 0 --out data/state
  for v in $TRAIN_VARIANTS; do
    [ -f "$OUT/${task}_state/$v/policy.safetensors" ] || exe train --data "data/state/$task" \
      --variant "$v" --features true --steps "$STEPS" --out "$OUT/${task}_state/$v"
  done
  [ -f "$OUT/${task}_state/eval.json" ] || exe evaluate --task "$task" \
    --runs "$OUT/${task}_state" --variants $EVAL_VARIANTS --episodes "$EPISODES"
done

# camera policies: colour + aligned depth rendered at the D435's 4:3 (128x96), 30 Hz with 40 ms
# to publication (sfp_ros/robot/camera_timing.py), fitted to the network's 96x96 as policy_node
# fits the live stream; joint states, no task features. Without a training-only target the
# policies misjudged where the object is (pick_lift / bimodal went to its mean position, reach
# stopped ~3 cm short), so the encoders also regress each demonstration's keypoint while
# training (--aux-weight, --aux-target keypoint: where the gripper closed or the episode
# ended, by forward kinematics of the recorded joints; the policy's inputs stay camera + joints).
for task in $IMAGE_TASKS; do
  steps=8000 aux=1.0
  [ "$task" = reach ] && steps=5000  # the shipped recipes
  steps=${CAMERA_STEPS:-$steps}       # e.g. 4000: the teaching rehearsal's recipe
  [ -d "data/camera/$task" ] || exe collect --task "$task" --episodes "$IMAGE_DEMOS" \
    --width 128 --height 96 --out data/camera
  for v in $IMAGE_TRAIN; do
    [ -f "$OUT/${task}_camera/$v/policy.safetensors" ] || exe train --data "data/camera/$task" \
      --variant "$v" --image true --depth true --features false --image-size 96x96 \
      --image-shift 4 --aux-weight "$aux" --aux-target keypoint --batch-size 64 --steps "$steps" \
      --out "$OUT/${task}_camera/$v"
  done
  [ -f "$OUT/${task}_camera/eval.json" ] || exe evaluate --task "$task" \
    --runs "$OUT/${task}_camera" --variants $IMAGE_EVAL --episodes "$EPISODES"
done

# the shipped checkpoints in the loop that runs: ROS-free and over DDS (the installed nodes)
for task in reach pick_lift; do
  ckpt=sfp_ros/checkpoints/${task}_camera_sfp.safetensors
  [ -f "$OUT/shipped/${task}_rosfree.json" ] || exe evaluate --task "$task" --checkpoint "$ckpt" \
    --episodes "$EPISODES" --out "$OUT/shipped/${task}_rosfree.json"
  [ -f "$OUT/shipped/${task}_dds.json" ] || exe evaluate --task "$task" --checkpoint "$ckpt" \
    --transport dds --episodes "$EPISODES" --out "$OUT/shipped/${task}_dds.json"
done

# every camera method in the loop that runs: the installed policy_node (dp_ddim: the DDPM
# weights with its `sampler: ddim` parameter) against sim_bridge, at each control rate
for task in $IMAGE_TASKS; do
  [ "$task" = bimodal ] && continue  # its DDS judge is reach's and pick_lift's only
  for rate in $DDS_RATES; do
    [ -f "$OUT/${task}_camera/dds_${rate}hz.json" ] || exe evaluate --task "$task" \
      --runs "$OUT/${task}_camera" --variants $IMAGE_EVAL --episodes "$EPISODES" \
      --transport dds --control-rate "$rate" --out "$OUT/${task}_camera/dds_${rate}hz.json"
  done
done

rows=()  # IMAGE_TASKS may leave some tasks' camera rows out
for f in "$OUT"/shipped/{reach,pick_lift}_{rosfree,dds}.json \
  "$OUT"/{reach,pick_lift,bimodal}_{state,camera}/eval.json \
  "$OUT"/{reach,pick_lift}_camera/dds_*hz.json; do
  if [ -f "$f" ]; then rows+=("$f"); fi
done
exe report "${rows[@]}" \
  --out docs/results --header "## Results (bash scripts/benchmark.sh, $EPISODES episodes per cell)"
