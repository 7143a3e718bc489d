#!/usr/bin/env python3
"""Turns Origami Simulator dumps (run.js dump) into the compact data the tests compare with:
per pattern, the app's flat vertex positions (SVG user units, the SVG's own y), its edges and
their assignments (NAME.json, from a dump of 0 steps); from a dump of N > 0 steps, the app's
node positions after them (NAME_pPERCENT_N.json: model units, the app's frame, node i =
vertex i of NAME.json). Data the app produced, nothing else.

    python3 tests/app-meshes/extract.py DUMP_DIR OUT_DIR
"""
import glob, json, os, sys

dumps, out = sys.argv[1], sys.argv[2]
for f in sorted(glob.glob(os.path.join(dumps, '*_p100.json'))):
    d = json.load(open(f))
    m = d['mesh']
    name = os.path.basename(f)[:-len('_p100.json')]
    if d['steps'] > 0:
        keep = {
            'source': d['pattern'].split('origami-simulator/', 1)[-1],
            'percent': 100,
            'steps': d['steps'],
            'positions': [[round(x, 9) for x in p] for p in d['final']['positions']],
        }
        with open(os.path.join(out, f"{name}_p100_{d['steps']}.json"), 'w') as o:
            json.dump(keep, o, separators=(',', ':'))
            o.write('\n')
        print(name, d['steps'], 'steps')
        continue
    # The pattern's path under ../shared/patterns/origami-simulator.
    src = d['pattern'].split('origami-simulator/', 1)[-1]
    keep = {
        'source': src,
        'vertices': [[round(x, 9) for x in p] for p in m['vertices_2d']],
        'edges': m['edges_vertices'],
        'assignments': m['edges_assignment'],
    }
    with open(os.path.join(out, name + '.json'), 'w') as o:
        json.dump(keep, o, separators=(',', ':'))
        o.write('\n')
    print(name, len(keep['vertices']), 'vertices', len(keep['edges']), 'edges')
