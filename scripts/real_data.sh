#!/usr/bin/env bash
# Real labelled LiDAR frames from public repositories, as bags: every file that
# data/real/manifest.tsv lists is taken from its repository at the pinned commit into
# data/real/raw/<source>/ (KITTI layout), checked against its sha256, and converted with
# `itx convert kitti`, one bag per frame, into data/real/bags/<source>/<frame>/.
#
# Usage: scripts/real_data.sh [REPOS]   (or REAL_DATA_REPOS=REPOS scripts/real_data.sh)
#
# REPOS holds a git clone (or bare mirror) of each repository as REPOS/<owner>/<name>, with
# the manifest's commit fetched. With a network:
#
#   cut -f2,3 data/real/manifest.tsv | tail -n +2 | sort -u | while read -r repo commit; do
#     git clone --bare "https://github.com/$repo" "REPOS/$repo"
#     git -C "REPOS/$repo" fetch origin "$commit"
#   done
#
# (Open3D-ML's commit is on its pull request 654: `git fetch origin pull/654/head` also works.)
# ITX names the binary (default target/release/itx; build it with `cargo build --release`).
#
# Why one bag per frame: the frames are independent snapshots with one sweep each, and the
# model stacks a sweep history; replayed together (`itx replay data/real/bags/<source>/*`),
# each bag starts a fresh front end, so no frame borrows another's sweeps.
#
# The data stay out of git (their licences are not ours): data/real/raw/ and data/real/bags/
# are ignored.
set -euo pipefail

cd "$(dirname "$0")/.."
repos=${1:-${REAL_DATA_REPOS:-}}
if [[ -z "$repos" ]]; then
  echo "usage: $0 REPOS   (or set REAL_DATA_REPOS); see the comment at the top" >&2
  exit 2
fi
itx=${ITX:-target/release/itx}
[[ -x "$itx" ]] || { echo "$itx is not an executable; build it or set ITX" >&2; exit 2; }

manifest=data/real/manifest.tsv
raw=data/real/raw
bags=data/real/bags

# How each source's frames sit on the sensor (see src/kitti/mod.rs for where the numbers
# come from): the height of the cloud's origin above the road, and where the labels' x y z is.
convert_options() {
  case "$1" in
    argoverse_kitti) echo "--lidar-height-m 0.33 --labels-at-box-centre" ;;
    *) echo "--lidar-height-m 1.73" ;;
  esac
}

# 1. Extract and check (afresh: nothing left over from another manifest).
rm -rf "${raw:?}"
tail -n +2 "$manifest" | while IFS=$'\t' read -r source repo commit path sha256 _sensor _what; do
  dir=$(basename "$(dirname "$path")")
  case "$dir" in
    velodyne | calib) ;;
    label | label_2) dir=label_2 ;;
    *) echo "$manifest: $path is not in a velodyne, label or calib folder" >&2; exit 1 ;;
  esac
  out="$raw/$source/$dir/$(basename "$path")"
  mkdir -p "$(dirname "$out")"
  git -C "$repos/$repo" show "$commit:$path" > "$out.part"
  actual=$(sha256sum "$out.part" | cut -d' ' -f1)
  if [[ "$actual" != "$sha256" ]]; then
    echo "$repo@$commit:$path: sha256 $actual, the manifest says $sha256" >&2
    exit 1
  fi
  mv "$out.part" "$out"
done

# 2. Convert: one bag per frame.
for source in $(tail -n +2 "$manifest" | cut -f1 | sort -u); do
  rm -rf "${bags:?}/$source"
  mkdir -p "$bags/$source"
  for points in "$raw/$source"/velodyne/*.bin; do
    frame=$(basename "$points" .bin)
    # shellcheck disable=SC2046 # the options are words
    "$itx" convert kitti --root "$raw/$source" --frames "$frame" \
      --out "$bags/$source/$frame" $(convert_options "$source")
  done
done
