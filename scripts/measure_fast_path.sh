#!/usr/bin/env bash
# The oracle's wall time and SAC-EPR's end-to-end rate with two safethrow binaries, alternating
# (two rounds), and each binary's learner floor; on a quiet machine.
#
#   OLD=/path/to/safethrow-before NEW=target/release/safethrow bash scripts/measure_fast_path.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OLD=${OLD:?give OLD=binary} NEW=${NEW:?give NEW=binary}
out=${OUT:-results/fast_path/measure.txt}
: > $out
for r in 1 2; do
  for b in OLD NEW; do
    bin=${!b}
    s=$(date +%s.%N)
    res=$($bin oracle --episodes 10 --obstacles 3 --budget 300 --workers 1 --json | python3 -c "import json,sys; d=json.load(sys.stdin); print(d.get('solvable_fraction', d.get('solvable', '?')), d['mean_throws'])")
    e=$(date +%s.%N)
    echo "oracle $b round $r: $(python3 -c "print(round($e-$s,2))") s, result $res" >> $out
  done
done
for r in 1 2; do
  for b in OLD NEW; do
    bin=${!b}
    rm -rf "/tmp/sacepr_$b"
    $bin --config configs/sac_epr.json train --obstacles 3 --steps 4000 --workers 1 --learner-threads 2 --oversubscribe --eval-every 100000 --out /tmp/sacepr_$b --force > /dev/null 2>&1
    echo "sac-epr $b round $r: $(tail -1 /tmp/sacepr_$b/progress.csv)" >> $out
  done
done
for b in OLD NEW; do
  bin=${!b}
  echo "learner $b: $($bin bench learner --algo sac --repr epr --obstacles 3 --threads 2 --seconds 5 --json | python3 -c "import json,sys; d=json.load(sys.stdin); print(d['ms_per_update'], 'ms/update')")" >> $out
done
