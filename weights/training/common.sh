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
