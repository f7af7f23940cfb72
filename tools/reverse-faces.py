#!/usr/bin/env python3
"""Copies a mesh collection with the winding of its faces reversed, for testing that a build
does not depend on it: every OFF and OBJ file under SRC is written to the same relative path
under DST with each face's vertex order reversed after its first vertex (all faces, or with
--fraction F a seeded random share of them), so that a polygon is cut into the same triangles
by a fan from its first vertex; other files (.cla, .csv manifests, README) are copied unchanged.
Coordinates are copied as text, so the reversed copy has exactly the original's vertices.

    tools/reverse-faces.py SRC DST [--fraction F] [--seed N]
"""
import argparse
import os
import random
import shutil
import sys


def reverse_off(lines, flip):
    out, i = [], 0
    # Header: "OFF" (maybe with the counts on the same line), comments and blank lines kept.
    counts = None
    while i < len(lines):
        line = lines[i]
        out.append(line)
        i += 1
        tokens = line.split('#')[0].split()
        if not tokens:
            continue
        if tokens[0].upper().endswith('OFF'):
            tokens = tokens[1:]
            if not tokens:
                continue
        counts = [int(t) for t in tokens[:2]]
        break
    if counts is None:
        raise ValueError('no OFF counts line')
    nv, nf = counts
    seen_v = seen_f = 0
    while i < len(lines):
        line = lines[i]
        i += 1
        tokens = line.split('#')[0].split()
        if not tokens or seen_v < nv:
            if tokens:
                seen_v += 1
            out.append(line)
            continue
        if seen_f < nf:
            seen_f += 1
            n = int(tokens[0])
            idx, rest = tokens[1:1 + n], tokens[1 + n:]
            if flip():
                idx = idx[:1] + idx[:0:-1]
            out.append(' '.join([tokens[0]] + idx + rest) + '\n')
        else:
            out.append(line)
    return out


def reverse_obj(lines, flip):
    out = []
    for line in lines:
        tokens = line.split()
        if tokens and tokens[0] == 'f' and flip():
            out.append(' '.join(['f', tokens[1]] + tokens[:1:-1]) + '\n')
        else:
            out.append(line)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('src')
    p.add_argument('dst')
    p.add_argument('--fraction', type=float, default=1.0)
    p.add_argument('--seed', type=int, default=1)
    a = p.parse_args()
    if not 0 <= a.fraction <= 1:
        sys.exit('--fraction must be in [0, 1]')
    if os.path.abspath(a.dst).startswith(os.path.abspath(a.src) + os.sep):
        sys.exit('DST must not be inside SRC')
    files = faces = 0
    for root, _, names in os.walk(a.src):
        for name in sorted(names):
            src = os.path.join(root, name)
            dst = os.path.join(a.dst, os.path.relpath(src, a.src))
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            ext = os.path.splitext(name)[1].lower()
            if ext not in ('.off', '.obj'):
                shutil.copyfile(src, dst)
                continue
            rng = random.Random(f'{a.seed}:{os.path.relpath(src, a.src)}')
            counter = [0]

            def flip():
                counter[0] += 1
                return a.fraction >= 1 or rng.random() < a.fraction

            with open(src, errors='surrogateescape') as f:
                lines = f.readlines()
            out = (reverse_off if ext == '.off' else reverse_obj)(lines, flip)
            with open(dst, 'w', errors='surrogateescape') as f:
                f.writelines(out)
            files += 1
            faces += counter[0]
    print(f'{files} meshes, {faces} faces written to {a.dst}')


if __name__ == '__main__':
    main()
