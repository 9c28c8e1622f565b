#!/usr/bin/env bash
# Reproduces docs/pusht.md: every method of the paper's Push-T table trained on Diffusion
# Policy's 206 human demonstrations (read where they lie, ../shared/data/pusht, or $PUSHT_DATA)
# and scored on Diffusion Policy's protocol (test seeds 100000-100049, <= 300 steps, best
# clip(coverage / 0.95)); two trainings at a time, one thread each, on 2 cores.
#   bash scripts/benchmark_pusht.sh      (state rows ~1 h, image rows ~1.5 h on 2 CPU cores,
#                                         their learning curve ~30 min more)
# The SFP authors' protocol (PD gain 500, the 5-D state, the next position as the action,
# seeds 500-549, <= 200 steps), its column merged into the same table:
#   PROTOCOL=sfp_authors IMAGE_ROWS= bash scripts/benchmark_pusht.sh
# Finished trainings and evaluations are skipped on a re-run (delete $OUT to start over).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
DATA=${PUSHT_DATA:-$ROOT/../shared/data/pusht/pusht_cchi_v7_replay.zarr}
PROTOCOL=${PROTOCOL:-diffusion_policy}
if [ "$PROTOCOL" = diffusion_policy ]; then OUT=${OUT:-out/pusht}; else OUT=${OUT:-out/pusht_sfp}; fi
STATE_STEPS=${STATE_STEPS:-40000}
IMAGE_STEPS=${IMAGE_STEPS:-16000}  # 41 epochs at batch 64; 8 checkpoints make the curve
STATE_ROWS=${STATE_ROWS:-"sfp_state dp_ddpm sfp_action sfp_k0 flow_chunk regression"}
# image rows: SFP by action imitation, the better of the two on state input here (the
# pusher lags its PD target, so imitating measured positions commands it too late)
IMAGE_ROWS=${IMAGE_ROWS-"sfp_action dp_ddpm"}
exe() { "$ROOT/install/sfp_ros/lib/sfp_ros/$1" "${@:2}"; }

train_row() {  # kind variant steps [train args]
  local kind=$1 v=$2 steps=$3 snapshots=10
  [ -f "$OUT/$kind/$v/policy.safetensors" ] && return
  [ "$kind" = image ] && snapshots=8
  mkdir -p "$OUT/$kind"
  OMP_NUM_THREADS=1 exe train --data "$DATA" --variant "$v" --steps "$steps" \
    --pusht-protocol "$PROTOCOL" --save-every $((steps / snapshots)) --out "$OUT/$kind/$v" "${@:4}" \
    > "$OUT/$kind/$v.log" 2>&1
}

pairs() {  # kind steps rows... : two trainings at a time
  local kind=$1 steps=$2; shift 2
  local rows=("$@") args=()
  [ "$kind" = image ] && args=(--image true --features false --image-shift 4 --batch-size 64)
  for ((i = 0; i < ${#rows[@]}; i += 2)); do
    train_row "$kind" "${rows[i]}" "$steps" "${args[@]}" &
    [ -n "${rows[i + 1]:-}" ] && train_row "$kind" "${rows[i + 1]}" "$steps" "${args[@]}" &
    wait
  done
}

pairs state "$STATE_STEPS" $STATE_ROWS
pairs image "$IMAGE_STEPS" $IMAGE_ROWS
variants=$(echo "$STATE_ROWS $IMAGE_ROWS" | tr ' ' '\n' | sort -u | tr '\n' ' ')
[[ " $variants " == *" dp_ddpm "* ]] && variants="$variants dp_ddim"
[[ " $variants " == *" sfp_state "* ]] && variants="$variants sfp_state_lead1"
kinds=state curve=(); [ -n "$IMAGE_ROWS" ] && kinds="state image" curve=(--curve image)
exe pusht_table --runs "$OUT" --protocol "$PROTOCOL" --observations $kinds --variants $variants \
  --merge "${curve[@]}" --out docs/pusht
