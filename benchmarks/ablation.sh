#!/bin/bash
# The caf-plus ablation: each lever off in turn, 3 seeds, the OTB sequences in ROOT (23 in ../shared).
# Usage: bash benchmarks/ablation.sh [ROOT] [OUT]   (then benchmarks/ablation_table.py, see docs/caf-plus.md)
# Rerunning resumes: finished jobs whose fingerprint matches are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=${1:-../shared/data/otb/sequences}
OUT=${2:-build/runs-ablation}
# one variant per line of ablation-labels.tsv, the first (the full caf-plus) excepted
T=$(tail -n +2 benchmarks/ablation-labels.tsv | cut -f1 | paste -sd, -)
exec .venv/bin/caftrack bench --root "$ROOT" --subset available --trackers "$T" --seeds 3 --out "$OUT" \
    --workers 2 --no-progress
