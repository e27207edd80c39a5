#!/bin/bash
# The main-protocol evaluations of docs/results.md, each into ${OUT_PREFIX:-runs/f3_}NAME.
# Usage: bash benchmarks/main_evals.sh CHECKPOINT NAME [NAME ...]
# NAMEs: oracle25 vgn vgn5 oracle18 oracle8 antipodal cgn meshes_vgn meshes_oracle25 (meshes: python examples/make_test_meshes.py runs/meshes)
set -u
CK=$1; shift
source .venv/bin/activate
ARGS="--controllers raw,scripted,grasptune --classes all --workers 2 --checkpoint $CK"
run() { name=$1; shift; echo "=== $name $(date)"; /usr/bin/time -f "wall %e s" grasptune eval "$@" $ARGS --out ${OUT_PREFIX:-runs/f3_}$name 2>&1 | grep -vE "━|^measured|estimated|constants\)"; }
for n in "$@"; do
  case $n in
    oracle25) run oracle25 --generator oracle --trials 5 --noise-mm 25 --noise-deg 15 ;;
    vgn) run vgn --generator vgn --occlusion 0,0.2,0.4 --trials 3 ;;
    vgn5) run vgn5 --generator vgn --occlusion 0,0.2,0.4 --trials 5 ;;
    oracle18) run oracle18 --generator oracle --trials 5 --noise-mm 18 --noise-deg 10 ;;
    oracle8) run oracle8 --generator oracle --trials 3 --noise-mm 8 --noise-deg 5 ;;
    antipodal) run antipodal --generator antipodal --occlusion 0,0.2,0.4 --trials 2 ;;
    cgn) run cgn --generator contact-graspnet --occlusion 0,0.2,0.4 --trials 2 ;;
    meshes_vgn) run meshes_vgn --generator vgn --objects runs/meshes --trials 3 ;;
    meshes_oracle25) run meshes_oracle25 --generator oracle --objects runs/meshes --trials 5 --noise-mm 25 --noise-deg 15 ;;
  esac
done
echo "=== done $(date)"
