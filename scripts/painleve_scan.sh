#!/bin/bash
# Share of VMC trials meeting a Painleve-flagged configuration under the hybrid contact
# model, over block mass x friction on the `original` geometry and on `optimized`
# (docs/dynamics.md §12, "Which designs reach it").
#   bash scripts/painleve_scan.sh [FIZZY_BINARY] [TRIALS] > scan.csv
set -euo pipefail
F=${1:-build/apps/fizzy}
N=${2:-200}
[ -x "$F" ] || { echo "painleve_scan.sh: '$F' is not an executable" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "body,m_b,mu,success,painleve_rate,sliding_share,flight_share,impacts_per_trial"
for body in original optimized; do
  for mb in 0.05 0.15 0.3; do
    for mu in 0.3 0.6 1.0 1.5; do
      if [ $body = optimized ]; then
        [ $mb = 0.15 ] || continue
        echo "{\"preset\": \"optimized\", \"mu\": $mu}" > "$tmp/d.json"; mbv=0.2765
      else
        echo "{\"preset\": \"original\", \"m_b\": $mb, \"mu\": $mu}" > "$tmp/d.json"; mbv=$mb
      fi
      nice -n 10 "$F" evaluate --controller vmc --design "$tmp/d.json" --trials "$N" --seed 0 --threads 1 \
        --contact hybrid --json 2>/dev/null > "$tmp/r.json"
      /usr/bin/python3 -c "
import json, sys; j = json.load(open(sys.argv[1])); m = j['modes']
print('$body,$mbv,$mu,%.3f,%.3f,%.3f,%.3f,%.2f' % (j['success_rate'], m['painleve_rate'],
      m['sliding_time_share'], m['flight_time_share'], m['impacts_per_trial']))" "$tmp/r.json"
    done
  done
done
