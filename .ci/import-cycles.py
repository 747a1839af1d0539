#!/usr/bin/env python3
"""File-level import graph of a Rust crate's src/ and its cycles (SCCs of size > 1).

Edges: `use crate::..`, `use super::..`, `use self::..`, `use child::..`, and in-code paths
`crate::a::b`, `super::x`, `child::x`. A path resolves to the file defining the longest module
prefix. A mod.rs/lib.rs's `mod child;` and `pub use child::..` re-exports are not edges.
Usage: import-cycles.py [SRC_DIR] [-v]   (default ./src); exits 1 when a cycle exists.
Run by .ci/run: brume keeps no import cycle between files (notes/architecture.md).
"""
import os, re, sys

args = [a for a in sys.argv[1:] if a != "-v"]
src = os.path.abspath(args[0] if args else "src")
files = {}  # module tuple -> file path
for root, _, names in os.walk(src):
    for n in names:
        if not n.endswith(".rs"):
            continue
        p = os.path.join(root, n)
        rel = os.path.relpath(p, src)[:-3].split(os.sep)
        if rel in (["lib"], ["main"]):
            mod = ()
            if rel == ["main"]:
                continue
        elif rel[-1] == "mod":
            mod = tuple(rel[:-1])
        else:
            mod = tuple(rel)
        files[mod] = p

def strip(text):
    # remove comments, strings, char literals (keep newlines)
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i); j = n if j < 0 else j
            i = j
        elif text.startswith("/*", i):
            d, j = 1, i + 2
            while j < n and d:
                if text.startswith("/*", j): d += 1; j += 2
                elif text.startswith("*/", j): d -= 1; j += 2
                else: j += 1
            out.append("\n" * text.count("\n", i, j)); i = j
        elif c == 'r' and re.match(r'r#*"', text[i:i+10]) and (i == 0 or not (text[i-1].isalnum() or text[i-1] == '_')):
            m = re.match(r'r(#*)"', text[i:]); h = m.group(1)
            j = text.find('"' + h, i + len(m.group(0))); j = n if j < 0 else j + 1 + len(h)
            out.append("\"\"" + "\n" * text.count("\n", i, j)); i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == '\\' else 1
            out.append("\"\"" + "\n" * text.count("\n", i, j)); i = j + 1
        elif c == "'":
            m = re.match(r"'(\\.[^']*|[^\\'])'", text[i:])
            if m: out.append("' '"); i += len(m.group(0))
            else: out.append(c); i += 1
        else:
            out.append(c); i += 1
    return "".join(out)

def expand(tree):
    """'a::{b, c::{d, e}}' -> [[a,b],[a,c,d],[a,c,e]]"""
    tree = re.sub(r"\s+as\s+\w+", "", tree)
    tree = re.sub(r"\s+", "", tree)
    def parse(s, i):
        # returns list of paths, new index; s[i:] starts an item list element
        prefix, items = [], []
        tok = ""
        while i < len(s):
            ch = s[i]
            if s.startswith("::", i):
                if tok: prefix.append(tok); tok = ""
                i += 2
            elif ch == "{":
                i += 1
                while True:
                    sub, i = parse(s, i)
                    items.extend(sub)
                    if i < len(s) and s[i] == ",": i += 1; continue
                    if i < len(s) and s[i] == "}": i += 1
                    break
                return [prefix + p for p in items] if items else [prefix], i
            elif ch in ",}":
                break
            else:
                tok += ch; i += 1
        if tok:
            prefix.append(tok)
        return [prefix], i
    paths, _ = parse(tree, 0)
    res = []
    for p in paths:
        res.append([x for x in p if x])
    return res

def children(mod):
    return {m[-1] for m in files if len(m) == len(mod) + 1 and m[:len(mod)] == mod}

def resolve(path):
    for k in range(len(path), -1, -1):
        if tuple(path[:k]) in files:
            return tuple(path[:k])
    return ()

edges = {m: {} for m in files}
for mod, p in files.items():
    is_parent = p.endswith("mod.rs") or p.endswith("lib.rs")
    text = strip(open(p, encoding="utf-8").read())
    # inline module stack via brace tracking
    ctx_at = []  # per char offset not stored; process statements by scanning
    stack = []   # (name, depth)
    depth = 0
    i, n = 0, len(text)
    line_of = lambda pos: text.count("\n", 0, pos) + 1
    def cur():
        return mod + tuple(s[0] for s in stack)
    def add(target, pos, why):
        if target == mod or target not in files:
            return
        edges[mod].setdefault(target, (line_of(pos), why))
    def absolute(segs, here):
        if not segs: return None
        if segs[0] == "crate": return segs[1:]
        if segs[0] in ("self",):
            return list(here) + segs[1:]
        if segs[0] == "super":
            h = list(here)
            while segs and segs[0] == "super":
                h = h[:-1]; segs = segs[1:]
            return h + segs
        if segs[0] in children(tuple(here)) or tuple(here) + (segs[0],) in files:
            return list(here) + segs
        return None
    tokre = re.compile(r"(?P<use>\b(?P<vis>pub(\([^)]*\))?\s+)?use\s+(?P<tree>[^;]+);)|(?P<mod>\bmod\s+(?P<mname>\w+)\s*(?P<mk>[{;]))|(?P<path>\b(?:crate|super|self)(?:::\w+)+|\b\w+::\w+)|(?P<br>[{}])")
    for m in tokre.finditer(text):
        if m.group("br"):
            if m.group("br") == "{": depth += 1
            else:
                depth -= 1
                if stack and stack[-1][1] == depth: stack.pop()
            continue
        if m.group("mod"):
            if m.group("mk") == "{":
                stack.append((m.group("mname"), depth)); depth += 1
            continue
        here = cur()
        if m.group("use"):
            vis = bool(m.group("vis"))
            for segs in expand(m.group("tree")):
                a = absolute(segs, here)
                if a is None: continue
                a = [s for s in a if s != "*"]
                t = resolve(a)
                if is_parent and vis and not stack and t[:len(mod)] == mod and len(t) > len(mod):
                    continue  # re-export of a descendant
                add(t, m.start(), "use " + "::".join(segs))
            continue
        segs = m.group("path").split("::")
        a = absolute(segs, here)
        if a is None: continue
        add(resolve(a), m.start(), m.group("path"))


def name(m):
    return os.path.relpath(files[m], os.path.dirname(src))

# Tarjan
index, low, onst, st, sccs, cnt = {}, {}, set(), [], [], [0]
sys.setrecursionlimit(10000)
def sc(v):
    index[v] = low[v] = cnt[0]; cnt[0] += 1; st.append(v); onst.add(v)
    for w in edges[v]:
        if w not in index:
            sc(w); low[v] = min(low[v], low[w])
        elif w in onst:
            low[v] = min(low[v], index[w])
    if low[v] == index[v]:
        comp = []
        while True:
            w = st.pop(); onst.discard(w); comp.append(w)
            if w == v: break
        sccs.append(comp)
for v in sorted(files):
    if v not in index: sc(v)
cyc = [c for c in sccs if len(c) > 1]
nedges = sum(len(e) for e in edges.values())
print(f"{len(files)} files, {nedges} edges, {len(cyc)} cycle(s)")
for c in sorted(cyc, key=lambda c: sorted(name(x) for x in c)):
    cs = set(c)
    print(f"cycle of {len(c)}: " + ", ".join(sorted(name(x) for x in c)))
    for a in sorted(c, key=name):
        for b, (ln, why) in sorted(edges[a].items(), key=lambda kv: name(kv[0])):
            if b in cs:
                print(f"  {name(a)}:{ln} -> {name(b)}   ({why})")

if "-v" in sys.argv:
    for a in sorted(files, key=name):
        for b, (ln, why) in sorted(edges[a].items(), key=lambda kv: name(kv[0])):
            print(f"{name(a)}:{ln} -> {name(b)}   ({why})")

sys.exit(1 if cyc else 0)
