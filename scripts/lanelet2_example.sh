#!/usr/bin/env bash
# The node's Lanelet2 reader on Lanelet2's own example map: takes
# lanelet2_maps/res/mapping_example.osm from the Lanelet2 repository at a pinned commit,
# checks its sha256, and reads it as `map.lanelet2_path` does (`itx lanelet2`), with the origin
# Lanelet2's tutorials project it from; it prints what was read and draws it to
# data/lanelet2/mapping_example.png.
#
# Usage: scripts/lanelet2_example.sh REPO
#
# REPO is a git clone (or bare mirror) of github.com/fzi-forschungszentrum-informatik/Lanelet2
# with the commit below. The map stays out of git (its licence is not ours): data/lanelet2/ is
# ignored. ITX names the binary (default target/release/itx).
set -euo pipefail

cd "$(dirname "$0")/.."
repo=${1:?usage: $0 LANELET2_REPO}
commit=ae39c8d673264afac2339c4f0252df53a7ba82dd
path=lanelet2_maps/res/mapping_example.osm
sha256=11561c763ed50322185139ec2dd041d6da72e1bd4e5fc3bb66f6b340d92c088f
itx=${ITX:-target/release/itx}
[[ -x "$itx" ]] || { echo "$itx is not an executable; build it or set ITX" >&2; exit 2; }

out=data/lanelet2
mkdir -p "$out"
git -C "$repo" show "$commit:$path" > "$out/mapping_example.osm"
echo "$sha256  $out/mapping_example.osm" | sha256sum --check --quiet
"$itx" lanelet2 "$out/mapping_example.osm" --lanelet2-origin 49,8.4 --png "$out/mapping_example.png"
