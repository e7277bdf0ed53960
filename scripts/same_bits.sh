#!/usr/bin/env bash
# Do two builds train the same networks? Short `--sync` runs (bit-for-bit reproducible from the
# seed) of each check below with binary A and binary B, then their policy and critic files'
# tensors compared byte for byte (the network spec beside them is left out: it moved from a
# tensor into the header's metadata). A refactor that claims "same bits" shows it here.
#
#   bash scripts/same_bits.sh OLD_BINARY NEW_BINARY [OUT_DIR]
#
# PFR checks pin `pfr.state` to the layout of the older build, and TD3's and DDPG's pre-tanh
# penalty to its loss (0), when B knows the keys and A does not (a config with them added for B
# only), so a build from before them compares too.
set -euo pipefail
cd "$(dirname "$0")/.."
a=${1:?usage: same_bits.sh OLD_BINARY NEW_BINARY [OUT_DIR]}
b=${2:?usage: same_bits.sh OLD_BINARY NEW_BINARY [OUT_DIR]}
out=${3:-$(mktemp -d /tmp/safethrow-same-bits.XXXXXX)}
mkdir -p "$out"

# name | config | steps | extra flags
checks=(
  "sac_pfr|configs/sac_pfr.json|600|"
  "td3_pfr|configs/sac_pfr.json|500|--algo td3"
  "sac_epr|configs/sac_epr.json|600|--obstacles 3"
  "td3_epr|configs/td3_epr.json|600|--obstacles 1"
  "ddpg_epr|configs/ddpg_epr.json|500|--obstacles 3"
)

knows_state() { "$1" config | grep -q '"state"'; }

# The config binary $1 reads for check file $2: for a PFR config given to a build that knows
# `pfr.state` while the other does not, the same file with the older layout pinned.
config_for() {
  local bin=$1 cfg=$2 other=$3
  if grep -q '"pfr"' "$cfg" && knows_state "$bin" && ! knows_state "$other"; then
    local pinned="$out/$(basename "$cfg" .json).kernel_object.json"
    python3 - "$cfg" "$pinned" <<'EOF'
import json, sys
cfg = json.load(open(sys.argv[1]))
cfg.setdefault("pfr", {})["state"] = "kernel_object"
cfg.setdefault("learner", {})["actor_preact_penalty"] = 0.0
json.dump(cfg, open(sys.argv[2], "w"), indent=2)
EOF
    echo "$pinned"
  else
    echo "$cfg"
  fi
}

# Whether two safetensors files hold the same tensors, name for name and byte for byte.
same_tensors() {
  python3 - "$1" "$2" <<'EOF'
import json, struct, sys
def tensors(path):
    raw = open(path, "rb").read()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    data = raw[8 + n :]
    return {k: (v["dtype"], v["shape"], data[v["data_offsets"][0] : v["data_offsets"][1]])
            for k, v in header.items() if k not in ("__metadata__", "policy.spec")}
a, b = tensors(sys.argv[1]), tensors(sys.argv[2])
sys.exit(0 if a == b and a else 1)
EOF
}

status=0
for check in "${checks[@]}"; do
  IFS='|' read -r name cfg steps flags <<<"$check"
  for side in a b; do
    bin=${!side}
    other=$([ "$side" = a ] && echo "$b" || echo "$a")
    # shellcheck disable=SC2086
    "$bin" --config "$(config_for "$bin" "$cfg" "$other")" train $flags --sync --steps "$steps" --seed 3 \
      --out "$out/$name.$side" --force >"$out/$name.$side.log" 2>&1 || { echo "$name: binary $side failed, see $out/$name.$side.log"; status=1; continue 2; }
  done
  same=yes
  for f in policy.safetensors critic.safetensors; do
    same_tensors "$out/$name.a/$f" "$out/$name.b/$f" || same=no
  done
  echo "$name ($steps steps, --sync): same bits: $same"
  [ "$same" = yes ] || status=1
done
exit $status
