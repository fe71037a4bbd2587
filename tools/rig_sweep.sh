#!/bin/bash
# rig_sweep.sh BIN BASECONFIG OUT "RIG ARGS".. : for each rig (make_rig.py arguments, e.g. "--seed 3" or
# "--rig E") sorts seeds 1-3 with the visual servo off and on (SERVO="true" for on only), no
# calibration, and appends one line per run to OUT: rig, servo, seed, sorted, first try, closings,
# misplaced, false "held", sim time s, first fault. Summed by rig_sweep_summary.py.
BIN=$1; BASE=$2; OUT=$3; shift 3
for rig in "$@"; do
  for servo in ${SERVO:-false true}; do
    tag=$(echo $rig | tr -d ' -')
    cfg=/tmp/sw_${tag}_$servo.toml
    bias=$(python3 "$(dirname "$0")/make_rig.py" $cfg $rig --base $BASE --set sort.visual_servo=$servo)
    for s in 1 2 3; do
      r=$($BIN --config $cfg sort --sim --headless --seed $s --json --sim-bias $bias 2>/dev/null | python3 -c "
import json,sys; d=json.load(sys.stdin); print(d.get('cubes_sorted_correctly'), d.get('first_try_successes'), d.get('grasp_attempts'), d.get('cubes_misplaced'), d.get('verify_false_positives'), round(d.get('sim_time_s') or 0,1), (d.get('faults') or [''])[0][:60])")
      echo "$tag servo=$servo seed=$s $r" >> $OUT
    done
  done
done
