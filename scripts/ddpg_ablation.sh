#!/usr/bin/env bash
# Regenerates docs/ablation.md's measurements into $OUT (default results/ablation): one process at a time, one
# thread each. The sizes are the ones docs/ablation.md reports, cut to fit about an hour on 2 shared cores.
# FROM=n starts at stage n.
set -euo pipefail
OUT=${OUT:-results/ablation}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
PY=${PY:-python}
mkdir -p "$OUT"
stage() { [ -n "${FROM:-}" ] && [ "$1" -lt "$FROM" ] && return 1; echo "== stage $1 $(date -u +%H:%M:%S)"; }
# the improved agent: a first and a later episode on one case, a first episode on three more
stage 1 && $PY -m ristool.bench_ddpg --variants hybrid --powers 5 --seeds 0 --episodes 2 --steps 5000 --out "$OUT/main_hybrid"
stage 2 && $PY -m ristool.bench_ddpg --variants hybrid --powers 5 30 --seeds 1 --episodes 1 --steps 5000 --out "$OUT/main_hybrid_b"
stage 2 && $PY -m ristool.bench_ddpg --variants hybrid --powers 30 --seeds 0 --episodes 1 --steps 5000 --out "$OUT/main_hybrid_c"
stage 3 && $PY -m ristool.bench_ddpg --variants table1 --powers 5 30 --seeds 0 --episodes 2 --steps 1000 --out "$OUT/main_table1"
stage 4 && $PY -m ristool.bench_ddpg --fig2 --hops 1 2 --distances 5 15 --realizations 2 --steps 200 --out "$OUT/fig2"
# frozen: train on episode 0's channel, then play the policy without learning on 8 unseen draws
if stage 5; then
  for m in ddpg ddpg_hybrid; do
    rm -rf "$OUT/frozen/$m"
    $PY -m ristool train method=$m system=fig3 pt=30 profile.episodes=1 profile.steps_per_episode=1000 \
        profile.checkpoint_every=1000 method.reference=null output_dir="$OUT/frozen/$m/train"
    $PY -m ristool evaluate method=$m system=fig3 pt=30 seed=11 profile.realizations=8 method.online=false \
        method.steps_per_episode=1 method.checkpoint="$OUT/frozen/$m/train/checkpoint.pt" output_dir="$OUT/frozen/$m/eval"
  done
  rm -rf "$OUT/frozen/manifold" "$OUT/frozen/off"
  $PY -m ristool evaluate method=manifold system=fig3 pt=30 seed=11 profile.realizations=8 output_dir="$OUT/frozen/manifold"
  $PY -m ristool evaluate method=ddpg_hybrid system=fig3 pt=30 seed=11 profile.realizations=8 \
      method.steps_per_episode=1 method.noise_std=0.0 output_dir="$OUT/frozen/off"
fi
stage 6 && $PY -m ristool.bench_ddpg --variants table1+fresh --powers 5 30 --seeds 1 --episodes 2 \
    --steps 1000 --out "$OUT/single_table1"
stage 7 && $PY -m ristool.bench_ddpg --variants hybrid-anchor hybrid-normalisation hybrid+channel_state hybrid+beta0.99 \
    hybrid+lr1e-3 hybrid+td3 hybrid+nodecay --powers 30 --seeds 1 --episodes 1 --steps 1000 --out "$OUT/single_hybrid"
stage 8 && $PY -m ristool.bench_ddpg --variants hybrid --powers 20 --seeds 0 --episodes 1 --steps 20000 --out "$OUT/long_hybrid"
# the anchor question (hybrid-anchor beat hybrid on the one case of stage 7): one more case
stage 9 && $PY -m ristool.bench_ddpg --variants hybrid-anchor --powers 5 --seeds 0 --episodes 1 --steps 3000 \
    --out "$OUT/single_hybrid_anchor"
echo "== done $(date -u +%H:%M:%S)"
