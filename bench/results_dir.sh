#!/usr/bin/env bash
# The folder a benchmark script's results go in when $OUT is not set:
#   results/bench/<date>_<card>_<commit>[_<what>]   e.g. results/bench/2026-12-16_h200_1b74aa3_table1
# (date in UTC; card from nvidia-smi, e.g. h100 / h200, else cpu; commit = the checkout's HEAD).
# Used as OUT=${OUT:-$(bash bench/results_dir.sh WHAT)}. On the device tool $OUT is its own
# folder: copy what comes back into the folder this prints (run it here, naming the card).
card=${CARD:-$(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | head -1 \
  | grep -oiE '\b[a-z][0-9]{2,4}\b' | head -1 | tr '[:upper:]' '[:lower:]')}
commit=$(git -C "$(dirname "$0")/.." rev-parse --short=7 HEAD 2>/dev/null || echo nogit)
echo "results/bench/$(date -u +%F)_${card:-cpu}_${commit}${1:+_$1}"
