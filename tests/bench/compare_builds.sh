#!/usr/bin/env bash
# Two builds of keylight on the eight shared volumes: the planned rigs (byte for byte), the
# images those rigs render (idiff), and the ray cast's time, the two builds alternating
# round by round (median of the per-round ratios NEW / OLD).
#
#   tests/bench/compare_builds.sh OLD_KEYLIGHT NEW_KEYLIGHT [OUT] [ROUNDS]
#
# Scenes: each volume with its reference transfer function, camera azimuth 30 and
# elevation 25, 512^2, sample step 0.5, 128^3 light volumes (as scenes/engine.json).
set -euo pipefail
old=$1 new=$2 out=${3:-bench-out/compare-builds} rounds=${4:-3}
data=${KEYLIGHT_DATA_DIR:-../shared/data}
data=$(cd "$data" && pwd)
mkdir -p "$out"
names=()
for f in "$data"/*.nrrd; do
  b=$(basename "$f" .nrrd); n=${b%%_[0-9]*}; names+=("$n")
  cat > "$out/$n.json" <<JSON
{"volume": "$f", "transfer_function": "$data/tf/$n.json",
 "camera": {"auto": {"azimuth": 30, "elevation": 25, "view_angle": 30}},
 "image": {"width": 512, "height": 512}, "sample_step": 0.5,
 "light_volume": {"resolution": 128, "aperture_deg": 60}}
JSON
done
for n in "${names[@]}"; do
  for side in old new; do
    bin=$old; [[ $side == new ]] && bin=$new
    "$bin" plan "$out/$n.json" -o "$out/$side-$n-rig.json" -q > /dev/null
    "$bin" render "$out/$n.json" --rig "$out/$side-$n-rig.json" -o "$out/$side-$n.png" -q
  done
  rig=same; cmp -s "$out/old-$n-rig.json" "$out/new-$n-rig.json" || rig=DIFFERENT
  # idiff exits non-zero when the images differ at all; its report says by how much.
  report=$(idiff "$out/old-$n.png" "$out/new-$n.png" 2>&1 || true)
  image=$( (grep -o 'Max error  = [^@]*\|[0-9]* pixels ([0-9.]*%) over 1e-06' <<< "$report" || true) | head -2 | tr '\n' ' ')
  echo "$n: rig $rig, image ${image:-identical}"
done
: > "$out/ray-cast.txt"
for r in $(seq "$rounds"); do
  for n in "${names[@]}"; do
    for side in old new; do
      bin=$old; [[ $side == new ]] && bin=$new
      ms=$("$bin" render "$out/$n.json" -o "$out/timing.png" 2>&1 | sed -n 's/.*ray cast \([0-9]*\) ms.*/\1/p')
      echo "$r $n $side $ms" >> "$out/ray-cast.txt"
    done
  done
done
for n in "${names[@]}"; do
  ratios=$(awk -v n="$n" '$2 == n {t[$1" "$3] = $4; r[$1] = 1}
                         END {for (i in r) printf "%.4f\n", t[i" new"] / t[i" old"]}' "$out/ray-cast.txt" | sort -n)
  count=$(wc -l <<< "$ratios")
  echo "$n: ray cast new / old, median of $count rounds: $(sed -n "$(( (count + 1) / 2 ))p" <<< "$ratios")"
done
