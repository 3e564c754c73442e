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
set -euo pipefail
cd "$(dirname "$0")/../.."
mkdir -p runs
[[ -f runs/v4-nemo.pt ]] || git show 14a00cb:weights/nemo.pt > runs/v4-nemo.pt
p=${1:?drop-out probability: 0, 0.25 or 0.5}
terms=(--jerk-weight 0.002 --reentry-weight 0.5) out=runs/ablation-dropout-$p
case ${2:-} in
  '') ;;
  control) terms=() out=runs/ablation-control-$p ;;
  jerk-only)
    w=${3:-0.002} out=runs/ablation-jerk-only-$p
    terms=(--jerk-weight "$w")
    [[ $w == 0.002 ]] || out=runs/ablation-jerk-$w-$p ;;
  reentry-only) terms=(--reentry-weight 0.5) out=runs/ablation-reentry-only-$p ;;
  *) echo "unknown variant '$2' (control, jerk-only, reentry-only)" >&2; exit 2 ;;
esac
export PYTHONPATH=python
.venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --model nemo \
  --out "$out" --init runs/v4-nemo.pt \
  --steps 120 --lr 1e-4 --seed 7 --bf16 off --threads 1 --val-every 40 \
  --mirror 0.5 --hand-dropout "$p" --rot-weight 2 "${terms[@]}"
