#!/usr/bin/env bash
# The standard quick set: 20 small instances (n = 4..12) of every generator family, the
# set that `orderbench run` solves by default.  Re-running this script is also the check
# that the shipped files still match the generator: `orderbench generate` leaves identical
# files alone and refuses to overwrite a file whose content differs.
#
#   bash instances/make_quick.sh            # from the repository root
#   ORDERBENCH=path/to/orderbench bash instances/make_quick.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OB="${ORDERBENCH:-}"
if [[ -z "$OB" ]]; then
    if [[ -x .venv/bin/orderbench ]]; then OB=.venv/bin/orderbench; else OB=orderbench; fi
fi
OUT=instances/quick

"$OB" generate --family paper --n 4 --seed 0 --count 4 --out-dir "$OUT"
for family in uniform clustered near-parallel ring; do
    "$OB" generate --family "$family" --n 5 --seed 0 --out-dir "$OUT"
    "$OB" generate --family "$family" --n 8 --seed 0 --count 2 --out-dir "$OUT"
    "$OB" generate --family "$family" --n 12 --seed 0 --out-dir "$OUT"
done

# Proven optima of both problems go into each file's "reference" block (exact solvers;
# about 10 s in all).  Files that already hold proven values are left as they are.
"$OB" reference "$OUT"/*.json
