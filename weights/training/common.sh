# Sourced by the run scripts of weights/training/: what every warm restart shares.
# start_weights COMMIT TAG: the shipped weights of COMMIT as runs/TAG-{nemo,avatarposer}.pt (once),
# so a run's starting point is named by the commit that shipped it, not by whatever weights/ holds.
start_weights() {
  local commit=$1 tag=$2 m
  mkdir -p runs
  for m in nemo avatarposer; do
    [[ -f runs/$tag-$m.pt ]] || git show "$commit:weights/$m.pt" > "runs/$tag-$m.pt"
  done
}

# warm_restart VERSION FROM STEPS LR SEED [nemo|avatarposer|both] [TRAINER ARGS...]: one warm restart of the recipe
# v4 set and v10 keeps (mirroring 0.5, hand drop-outs 0.25, HMD-NeMo's local rotations x2 in its
# loss, AvatarPoser's own loss; cosine after 50 warm-up steps; float32; validation and a
# checkpoint every 40 steps, so a re-run resumes), from runs/FROM-{nemo,avatarposer}.pt into
# runs/{nemo,avatarposer}-VERSION, on NEMO_TRAIN_THREADS threads (default 1). "both": HMD-NeMo,
# then AvatarPoser at the same budget. TRAINER ARGS go to both models' trainer as they are (a
# one-change run's change, e.g. --ht-fraction 0.75), after the model's own loss arguments, so one
# of those given again overrides it (the trainer's argparse keeps the last value: v16.sh).
warm_restart() {
  local version=$1 from=$2 steps=$3 lr=$4 seed=$5 model=${6:-both} loss=()
  local extra=("${@:7}")
  case $model in
    nemo) loss=(--rot-weight 2) ;;
    avatarposer) ;;
    both) warm_restart "${@:1:5}" nemo "${extra[@]}" && warm_restart "${@:1:5}" avatarposer "${extra[@]}"; return ;;
    *) echo "warm_restart: nemo, avatarposer or both, got $model" >&2; return 2 ;;
  esac
  PYTHONPATH=python .venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors \
    --steps "$steps" --lr "$lr" --seed "$seed" --bf16 off --mirror 0.5 --hand-dropout 0.25 \
    --threads "${NEMO_TRAIN_THREADS:-1}" --val-every 40 --model "$model" --out "runs/$model-$version" \
    "${loss[@]}" "${extra[@]}" --init "runs/$from-$model.pt"
}
