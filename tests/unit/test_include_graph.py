#!/usr/bin/env python3
"""The daemon's include graph has no cycle.

A module is a .c file and its .h (room.c + room.h is `room`); module A
depends on module B when A's .c or .h includes B's header. The daemon's
files (server/, server/net/; the tool in server/cli/ apart) must form a
graph without cycles, so that each part can be read, changed and tested
with only the parts below it (issue 21: eight files once formed one cycle).
Run with the server directory; `--print` prints the graph, one module and
its dependencies a line.
"""
import os
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def modules(root):
    """{module: set of server headers its .c and .h include}"""
    dirs = [d for d in (root, os.path.join(root, 'net')) if os.path.isdir(d)]
    headers = {}
    files = {}
    for d in dirs:
        for name in os.listdir(d):
            base, ext = os.path.splitext(name)
            if ext not in ('.c', '.h'):
                continue
            files.setdefault(base, []).append(os.path.join(d, name))
            if ext == '.h':
                headers[name] = base
    graph = {}
    for mod, paths in files.items():
        deps = set()
        for p in paths:
            with open(p, encoding='utf-8') as f:
                for inc in INCLUDE.findall(f.read()):
                    dep = headers.get(os.path.basename(inc))
                    if dep and dep != mod:
                        deps.add(dep)
        graph[mod] = deps
    return graph


def cycles(graph):
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def main():
    args = [a for a in sys.argv[1:] if a != '--print']
    if len(args) != 1 or not os.path.isdir(args[0]):
        print('usage: test_include_graph.py [--print] SERVER_DIR', file=sys.stderr)
        return 2
    graph = modules(args[0])
    if '--print' in sys.argv:
        for m in sorted(graph):
            print('%-14s -> %s' % (m, ' '.join(sorted(graph[m])) or '-'))
    found = cycles(graph)
    for c in found:
        print('FAIL: include cycle among %s' % ', '.join(c))
    print('%d modules, %d cycles' % (len(graph), len(found)))
    return 1 if found else 0


if __name__ == '__main__':
    sys.exit(main())
