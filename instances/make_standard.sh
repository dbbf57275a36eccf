#!/usr/bin/env bash
# The standard library: every generator family at n = 10, 15, 20, 25, 30, 50, 100, 200, 500
# and 1000 with seeds 0, 1, 2 (and the paper's n = 4 example, seeds 0..2), then its manifest.
# Re-running it is the check that the shipped files still match the generator: `orderbench
# generate` leaves identical files (and files that only gained reference values) alone and
# refuses to overwrite a file whose agents differ.  References are added by
# instances/make_references.py (hours; resumable), never by this script.
#
#   bash instances/make_standard.sh            # from the repository root
set -euo pipefail
cd "$(dirname "$0")/.."
OB="${ORDERBENCH:-}"
if [[ -z "$OB" ]]; then
    if [[ -x .venv/bin/orderbench ]]; then OB=.venv/bin/orderbench; else OB=orderbench; fi
fi
OUT=instances/standard

"$OB" generate --family paper --n 4 --seed 0 --count 3 --out-dir "$OUT"
for family in uniform clustered near-parallel ring; do
    for n in 10 15 20 25 30 50 100 200 500 1000; do
        "$OB" generate --family "$family" --n "$n" --seed 0 --count 3 --out-dir "$OUT"
    done
done
"$OB" instances --write-manifest "$OUT"
