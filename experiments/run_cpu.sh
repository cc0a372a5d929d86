#!/usr/bin/env bash
# Every CPU experiment in sequence, then every result page (results/experiments/) and figure (results/figures/) from their results.
#   bash experiments/run_cpu.sh [experiment ...]      (default: all below; ~1.5 h on 2 cores)
set -eu
cd "$(dirname "$0")/.."
PY=${PY:-python}
[ -x .venv/bin/python ] && [ "$PY" = python ] && PY=.venv/bin/python
mkdir -p multirun
TAG=${TAG:-$(date +%Y-%m-%d)/cpu}
EXPS=${*:-table1 no_compensation ablate_encoding ablate_qc ablate_mesh ablate_window ablate_stride ablate_size}
for e in $EXPS; do
  echo "=== $e $(date +%T)"
  JAX_PLATFORMS=${JAX_PLATFORMS:-cpu} $PY -m inrjax -m "experiment=$e" progress=false "hydra.sweep.dir=multirun/$e/$TAG" \
    > "multirun/$e.log" 2>&1 || { echo "$e failed: see multirun/$e.log"; tail -5 "multirun/$e.log"; }
done
$PY -m experiments.report
