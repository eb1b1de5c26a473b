#!/usr/bin/env bash
# Regroups the three staging parts that ../shared/device/prepare.sh makes (.device/p0, p1, p2) into
# two, .device/s0 and .device/s1, so that a fresh GPU machine is ready after two calls, not three,
# and the second of them can also start the training (TRAINING.md, "Two staging calls").
#
#   bash tools/device_repack.sh            # after prepare.sh; CAP_BYTES=N sets s0's size
#
# Why it fits: what one call may carry is 64 MiB with the working tree. s0 (~56.7 MB) travels with a
# tree of ~5.4 MB once every `checkpoints/*.pt` and the shipped policy's `policy.pt`, `policy.onnx`
# and `checkpoint.pt` are moved out of it; s1 (~40.2 MB) travels with that tree, the one resume
# checkpoint (~15 MB) and the Warp cache archive (~0.8 MB). Each part holds the same stage.sh, which
# installs once all pieces are in /tmp/stage, whichever part brought them, so s0 then s1 prints
# DEVICE_READY. Files are hard links to those in p0..p2 (no second copy on disk); the sizes that
# would travel with each call are printed at the end.
set -euo pipefail
root=$(git rev-parse --show-toplevel)
dev=$root/.device
cap=${CAP_BYTES:-56700000}
limit=67108864  # 64 MiB
for k in 0 1 2; do
  [[ -f $dev/p$k/stage.sh ]] \
    || { echo "no $dev/p$k/stage.sh: run bash ../shared/device/prepare.sh first" >&2; exit 2; }
done
rm -rf "$dev/s0" "$dev/s1"; mkdir -p "$dev/s0" "$dev/s1"
for s in s0 s1; do cp -l "$dev/p0/stage.sh" "$dev/$s/"; done
size() { find "$@" -type f -printf '%s\n' | awk '{t += $1} END {print t + 0}'; }  # bytes of files
# largest first into s0 while it stays under the cap; the rest into s1
used=$(size "$dev/s0")  # bytes in s0 so far (its stage.sh)
find "$dev"/p[012] -type f ! -name stage.sh -printf '%s %p\n' | sort -rn |
while read -r bytes f; do
  to=s1; (( used + bytes > cap )) || { to=s0; used=$(( used + bytes )); }
  cp -l "$f" "$dev/$to/"
done
want=(warpso.xz.00 warpso.xz.01 warpso.xz.02 warp_py.tar.xz)
for w in "${want[@]}"; do
  ls "$dev"/s[01]/"$w" >/dev/null 2>&1 || { echo "missing $w in s0/s1" >&2; exit 1; }
done
# what travels: tracked and untracked-not-ignored files, less what the staging moves out
cd "$root"
tree=$(git ls-files -co --exclude-standard -z | grep -zv -e '^checkpoints/.*\.pt$' \
  -e '^policies/target_known/policy\.' -e '^policies/target_known/checkpoint\.pt$' |
  xargs -0 -r stat -c %s 2>/dev/null | awk '{t += $1} END {print t + 0}') || true  # moved out: 0
ckpt=${RESUME:-$(ls -S checkpoints/*.pt 2>/dev/null | head -1 || true)}
cache=$(ls .device/warpcache_*.tar.xz 2>/dev/null | head -1 || true)
s0=$(( tree + $(size "$dev/s0") ))
s1=$(( tree + $(size "$dev/s1" ${ckpt:+"$ckpt"} ${cache:+"$cache"}) ))
printf 'call 1 carries .device/s0: %d bytes with the tree (limit %d)\n' "$s0" "$limit"
printf 'call 2 carries .device/s1 %s %s: %d bytes with the tree\n' "${ckpt:-}" "${cache:-}" "$s1"
(( s0 <= limit && s1 <= limit )) \
  || { echo "over the limit: lower CAP_BYTES, or move more out of the tree" >&2; exit 1; }
