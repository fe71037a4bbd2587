#!/usr/bin/env python3
# rig_sweep_summary.py FILE... : per rig and servo setting, sorted / first try of all cubes, misplaced, FP, s per cube
import sys, collections
agg = collections.OrderedDict()
for f in sys.argv[1:]:
    for line in open(f):
        p = line.split()
        if len(p) < 9 or p[3] == 'None': continue
        key = (p[0], p[1])
        a = agg.setdefault(key, [0, 0, 0, 0, 0, 0.0, 0, 0])
        sorted_, first, att, mis, fp, t = int(p[3]), int(p[4]), int(p[5]), int(p[6]), int(p[7]), float(p[8])
        a[0] += sorted_; a[1] += first; a[2] += att; a[3] += mis; a[4] += fp; a[5] += t; a[6] += 6; a[7] += 1 if len(p) > 9 else 0
for (rig, servo), a in agg.items():
    spc = a[5] / a[0] if a[0] else float('nan')
    print('%-10s %-12s sorted %2d/%d first %2d (%3.0f %%) misplaced %d FP %d  %.1f s/cube%s' % (
        rig, servo, a[0], a[6], a[1], 100.0 * a[1] / a[6], a[3], a[4], spc, '  faults %d' % a[7] if a[7] else ''))
