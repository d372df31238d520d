cd /work/main
R=runs
declare -A CK=( [s0_60min]=$R/2026-12-24_07-54-12_static_k0_r75_s0 [s1_46min]=$R/2026-12-24_08-54-42_static_k0_r75_s1 [s2_46min]=$R/2026-12-24_09-47-43_static_k0_r75_s2 [distilled]=models/a3c_distilled_static.pt )
for SEED in $SEEDS; do for T in $TEMPS; do for N in s0_60min s1_46min s2_46min distilled; do
  H=student; [ $N = distilled ] && H=policy
  D=/tmp/te/ev/seed${SEED}/${N}_T$T; mkdir -p $(dirname $D)
  .venv/bin/python -m pomrl.evaluate agent=checkpoint ckpt=${CK[$N]} head=$H opp=static games=200 seed=$SEED policy_mode=sample temperature=$T log_every=0 hydra.run.dir=$D > $D.log 2>&1
  echo "seed=$SEED T=$T $N $(tail -1 $D.log)"
done; done; done
