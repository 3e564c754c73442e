#!/usr/bin/env bash
# The clean hand drop-out ablation (issue 21, item 4; none of its runs shipped): HMD-NeMo from
# ONE starting point (the shipped nemo-v4, commit 14a00cb: runs/v4-nemo.pt as weights/training/
# v5.sh extracts it), three runs that differ only in the drop-out probability P (0, 0.25, 0.5):
# the same 120 steps, seed 7, peak lr 1e-4 (cosine), mirroring 0.5, float32, one thread each.
# The loss is v4's (rotations x2) with the re-entry term at v5's weight (0.5) and the jerk term
# at a fifth of it (0.002): v5 and v6 showed the two terms at 0.5 / 0.01 halve the network's
# snap and cut jitter, but 660 steps of them at 1.5-3e-4 cost 0.04-0.29 cm of MPJPE. Compared on
# streamed validation (`nemo eval --subset validation`), never on test. Resumable: re-run with
# the same argument to continue (checkpoints every 40 steps).
#   bash weights/training/ablation-dropout.sh 0|0.25|0.5
# The control: the same run at P with neither new term (v4's loss exactly), to tell what the
# warm restart costs from what the terms cost:
#   bash weights/training/ablation-dropout.sh 0.25 control
# and each term alone, to tell which one costs the accuracy:
#   bash weights/training/ablation-dropout.sh 0.25 jerk-only|reentry-only
# and the jerk term alone at another weight (the next candidate; default 0.002):
#   bash weights/training/ablation-dropout.sh 0.25 jerk-only 0.01
# and AvatarPoser from its v4 weights at the same budget and augmentations (the baseline any of
# these would ship beside: equal steps x batch from equal starts):
#   bash weights/training/ablation-dropout.sh 0.25 avatarposer
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 14a00cb v4
p=${1:?drop-out probability: 0, 0.25 or 0.5}
model=nemo terms=(--jerk-weight 0.002 --reentry-weight 0.5) out=runs/ablation-dropout-$p
case ${2:-} in
  '') ;;
  control) terms=() out=runs/ablation-control-$p ;;
  jerk-only)
    w=${3:-0.002} out=runs/ablation-jerk-only-$p
    terms=(--jerk-weight "$w")
    [[ $w == 0.002 ]] || out=runs/ablation-jerk-$w-$p ;;
  reentry-only) terms=(--reentry-weight 0.5) out=runs/ablation-reentry-only-$p ;;
  avatarposer) model=avatarposer terms=() out=runs/ablation-avatarposer-$p ;;
  *) echo "unknown variant '$2' (control, jerk-only, reentry-only, avatarposer)" >&2; exit 2 ;;
esac
[[ $model == nemo ]] && terms+=(--rot-weight 2)
export PYTHONPATH=python
.venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --model "$model" \
  --out "$out" --init "runs/v4-$model.pt" \
  --steps 120 --lr 1e-4 --seed 7 --bf16 off --threads 1 --val-every 40 \
  --mirror 0.5 --hand-dropout "$p" "${terms[@]}"
