# Sourced by setup.sh and test.sh: stop with a clear message, before pip or cargo fails half-way
# with "No space left on device", when the disk cannot hold what comes next. The sizes are
# measured on a clean clone (BENCHMARKS.md, "CI and its disk").
# need_disk GIB WHAT
need_disk() {
  local need=$1 what=$2 free mount
  free=$(( $(df -Pk . | awk 'NR == 2 { print $4 }') / 1048576 ))
  mount=$(df -P . | awk 'NR == 2 { print $6 }')
  if (( free < need )); then
    echo "nemo: $free GiB free on $mount; $what needs about $need GiB. Free some space and run it again." >&2
    exit 1
  fi
}
