#!/usr/bin/env python3
"""make_rig.py OUT.toml [--seed N | --rig NAME] [--set section.key=value ...] [--base CONFIG]

Writes a config copy of the shipped config (default ./config/visarm.toml) whose
[sim.arm] truth is a hidden-style rig, and prints the --sim-bias string to use with it.
  --rig D|E|nominal : the fixed rigs of the notes (D: gains 3 %, links 2 mm, bracket 3 mm/1 deg,
                      compliance +50 %; E: gains 5 %, links 3 mm, bracket 5 mm/3 deg, compliance -50 %)
  --seed N          : a random rig in issue 18's ranges: biases +-8 deg, gains 0.95..1.05,
                      a_mm/d_mm +-3 mm, alpha +-0.5 deg, mount +-5 mm / +-3 deg, compliance 20..60
  --set k=v         : other edits, e.g. --set sort.visual_servo=true --set calibration.views=16
The bias string goes to stdout (last line): pass it as --sim-bias."""
import random, re, sys

def fmt(x):
    return repr(round(x, 3))

def rig_values(args):
    if args.get('rig') == 'D':
        return dict(gain=[1.03, 0.97, 1.02, 0.98, 1.0], a=[0, 2, -2, 1.5, 0], d=[1.5, 0, 0, 0, -2],
                    alpha=[0]*5, mt=[3, -3, 3], mr=[1, -1, 1], comp=60.0,
                    bias=dict(base=2, shoulder=-2, elbow=2, wrist_pitch=-2))
    if args.get('rig') == 'E':
        return dict(gain=[1.05, 0.95, 1.04, 0.96, 1.0], a=[0, 3, -3, 2, 0], d=[2, 0, 0, 0, -3],
                    alpha=[0]*5, mt=[5, -5, 5], mr=[3, -3, 3], comp=20.0,
                    bias=dict(base=-4, shoulder=3, elbow=-3, wrist_pitch=4))
    if args.get('rig') == 'nominal':
        return dict(gain=[1.0]*5, a=[0]*5, d=[0]*5, alpha=[0]*5, mt=[0]*3, mr=[0]*3, comp=40.0,
                    bias=dict(base=0, shoulder=0, elbow=0, wrist_pitch=0))
    r = random.Random(int(args.get('seed', 1)))
    u = lambda a: r.uniform(-a, a)
    return dict(gain=[1 + u(0.05) for _ in range(4)] + [1.0], a=[u(3) for _ in range(5)],
                d=[u(3) for _ in range(5)], alpha=[u(0.5) for _ in range(5)],
                mt=[u(5) for _ in range(3)], mr=[u(3) for _ in range(3)], comp=r.uniform(20, 60),
                bias=dict(base=u(8), shoulder=u(8), elbow=u(8), wrist_pitch=u(8)))

def main():
    argv = sys.argv[1:]
    out = argv.pop(0)
    import os
    # The config of the checkout we run from (its binary knows its keys), else main's.
    base = 'config/visarm.toml' if os.path.exists('config/visarm.toml') else None
    args, sets = {}, []
    while argv:
        a = argv.pop(0)
        if a == '--seed': args['seed'] = argv.pop(0)
        elif a == '--rig': args['rig'] = argv.pop(0)
        elif a == '--set': sets.append(argv.pop(0))
        elif a == '--base': base = argv.pop(0)
        else: sys.exit('unknown argument ' + a)
    if base is None:
        sys.exit('run from a checkout (config/visarm.toml) or pass --base CONFIG')
    v = rig_values(args)
    s = open(base).read()
    names = ['base', 'shoulder', 'elbow', 'wrist_pitch', 'wrist_roll']
    arm = s.index('[sim.arm]')
    end = s.index('\n[', arm + 1)
    body = s[arm:end]
    body = re.sub(r'^gain = .*$', 'gain = { %s }' % ', '.join('%s = %s' % (n, fmt(g)) for n, g in zip(names, v['gain'])), body, flags=re.M)
    body = re.sub(r'^dh_error = .*$', 'dh_error = { a_mm = [%s], d_mm = [%s], alpha_deg = [%s] }' % tuple(', '.join(fmt(x) for x in v[k]) for k in ('a', 'd', 'alpha')), body, flags=re.M)
    body = re.sub(r'^mount_error = .*$', 'mount_error = { translation_mm = [%s], rotation_rpy_deg = [%s] }' % (', '.join(fmt(x) for x in v['mt']), ', '.join(fmt(x) for x in v['mr'])), body, flags=re.M)
    body = re.sub(r'^shoulder_compliance_deg_per_kg_m = [0-9.]+', 'shoulder_compliance_deg_per_kg_m = %s' % fmt(v['comp']), body, flags=re.M)
    s = s[:arm] + body + s[end:]
    for kv in sets:
        k, val = kv.split('=', 1)
        sec, key = k.rsplit('.', 1)
        i = s.index('[%s]\n' % sec)
        j = s.find('\n[', i + 1)
        j = len(s) if j < 0 else j
        seg = s[i:j]
        seg2, n = re.subn(r'^%s = [^#\n]*' % re.escape(key), '%s = %s   ' % (key, val), seg, flags=re.M)
        if n == 0:
            sys.exit('no key %s in [%s]' % (key, sec))
        s = s[:i] + seg2 + s[j:]
    open(out, 'w').write(s)
    print(','.join('%s=%s' % (k, fmt(x)) for k, x in v['bias'].items()))

main()
