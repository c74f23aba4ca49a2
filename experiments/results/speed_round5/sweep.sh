#!/bin/bash
# The Fig. 5 sweep: a093081 (its own default objective = the paper's), this checkout with the cache off, and warm
cd /tmp/swb
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
for i in 1 2 3; do
  if [ $i = 1 ]; then
    rm -rf old; s=$(date +%s.%N); env -u PYTHONPATH OLLIE_MB_CACHE=off /work/oldvenv/bin/ollie-mb sweep --param jump_height --values 0.25:0.55:0.05 --out old --no-progress > old.log 2>&1; e=$(date +%s.%N); echo "a093081 run $i: $(echo "$e - $s" | bc) s; $(grep 'solved in' old.log | cut -c1-80)"
  fi
  rm -rf off; s=$(date +%s.%N); PYTHONPATH=/work/main OLLIE_MB_CACHE=off /work/devvenv/bin/ollie-mb sweep --param jump_height --values 0.25:0.55:0.05 --set time_weight=0 --out off --no-progress > off.log 2>&1; e=$(date +%s.%N); echo "now off run $i: $(echo "$e - $s" | bc) s; $(grep 'solved in' off.log | cut -c1-80)"
  rm -rf warm; s=$(date +%s.%N); PYTHONPATH=/work/main OLLIE_MB_CACHE=/tmp/sweep_cache /work/devvenv/bin/ollie-mb sweep --param jump_height --values 0.25:0.55:0.05 --set time_weight=0 --out warm --no-progress > warm.log 2>&1; e=$(date +%s.%N); echo "now warm run $i: $(echo "$e - $s" | bc) s; $(grep 'solved in' warm.log | cut -c1-80)"
done
uptime
