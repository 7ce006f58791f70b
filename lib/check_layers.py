#!/usr/bin/env python3
"""check_layers: lib/'s include graph against its declared layers.

lib/meson.build declares the layers in order, each with the layers it may
use; a layer is compiled with only those include directories, so an upward
include in a .c fails to build. This check covers what the compiler cannot:
a header with an upward include that no .c of its own layer includes, a file
outside any layer, a header that exists twice. It names every offending
include.

usage: check_layers.py LIBDIR NAME:USE,USE ...   (in build order)
exit 0 when the graph respects the layers, 1 (with one line per problem) else.
"""
import os
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')
BUILD_HEADERS = {"av_config.h"}  # written by the build (meson.build), any layer may use it


def parse_layers(specs):
    layers, order = {}, []
    for spec in specs:
        name, _, uses = spec.partition(":")
        uses = [u for u in uses.split(",") if u]
        for u in uses:
            if u not in layers:
                sys.exit(f"check_layers: layer {name} uses {u}, which is not declared before it")
        # what a layer sees: itself, what it uses, and what they see
        seen = {name}
        for u in uses:
            seen |= layers[u]
        layers[name] = seen
        order.append(name)
    return layers, order


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    libdir = argv[1]
    layers, order = parse_layers(argv[2:])
    problems = []
    home = {}  # header name -> layer
    for entry in sorted(os.listdir(libdir)):
        path = os.path.join(libdir, entry)
        if entry.endswith((".c", ".h")):
            problems.append(f"lib/{entry}: outside any layer (put it in one of {', '.join(order)})")
        elif os.path.isdir(path) and entry not in layers:
            problems.append(f"lib/{entry}/: a folder that is not a declared layer")
    for name in order:
        for f in sorted(os.listdir(os.path.join(libdir, name))):
            if f.endswith(".h"):
                if f in home:
                    problems.append(f"{f}: in both lib/{home[f]}/ and lib/{name}/")
                home[f] = name
    for name in order:
        for f in sorted(os.listdir(os.path.join(libdir, name))):
            if not f.endswith((".c", ".h")):
                continue
            with open(os.path.join(libdir, name, f), encoding="utf-8") as fh:
                for lineno, line in enumerate(fh, 1):
                    m = INCLUDE.match(line)
                    if not m or m.group(1) in BUILD_HEADERS:
                        continue
                    target = m.group(1)
                    where = f"lib/{name}/{f}:{lineno}"
                    if target not in home:
                        problems.append(f"{where}: includes {target}, which is in no layer")
                    elif home[target] not in layers[name]:
                        problems.append(
                            f"{where}: includes {target} of layer {home[target]}, which "
                            f"{name} may not use (it sees {', '.join(sorted(layers[name]))})")
    for p in problems:
        print(p)
    if problems:
        return 1
    print(f"lib layers: {len(home)} headers in {len(order)} layers "
          f"(in build order: {', '.join(order)}), every include goes down or stays")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
