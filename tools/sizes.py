#!/usr/bin/env python3
"""Lists Rust files over 800 lines (tests too) and functions over 100 lines (outside tests),
the structure's size limits (ARCHITECTURE.md). Exit status 1 when any is found. Function bodies are measured
from the `fn` line to its closing brace, skipping braces in strings, chars and comments.
"""
import re, sys, pathlib

FILE_LIMIT, FN_LIMIT = 800, 100
FN = re.compile(r'^\s*(pub(\([^)]*\))?\s+)?((const|async|unsafe|extern "C")\s+)*fn\s+(\w+)')


def strip(line, in_block):
    """The line without strings, chars and comments; whether a block comment is still open."""
    out, i = [], 0
    while i < len(line):
        if in_block:
            j = line.find('*/', i)
            if j < 0:
                return ''.join(out), True
            i, in_block = j + 2, False
        elif line.startswith('//', i):
            break
        elif line.startswith('/*', i):
            in_block, i = True, i + 2
        elif line[i] == '"':
            i += 1
            while i < len(line) and line[i] != '"':
                i += 2 if line[i] == '\\' else 1
            i += 1
        elif line[i] == "'" and re.match(r"'(\\.|[^\\'])'", line[i:i + 4]):
            i += len(re.match(r"'(\\.[^']*|[^\\'])'", line[i:]).group(0))
        else:
            out.append(line[i]); i += 1
    return ''.join(out), in_block


def functions(lines):
    # `parens` counts open ( and [: a `;` inside them (an array type `[T; N]` in a
    # signature) ends no declaration.
    in_block, stack, depth, parens = False, [], 0, 0
    for n, raw in enumerate(lines, 1):
        m = FN.match(raw)
        code, in_block = strip(raw, in_block)
        if m:
            stack.append((m.group(5), n, depth))
        for ch in code:
            if ch in '([':
                parens += 1
            elif ch in ')]':
                parens = max(parens - 1, 0)
            elif ch == '{':
                depth += 1
            elif ch == '}':
                depth -= 1
                while stack and stack[-1][2] == depth and stack[-1][1] <= n:
                    name, start, _ = stack.pop()
                    yield name, start, n - start + 1
            elif ch == ';' and parens == 0 and stack and stack[-1][2] == depth:
                stack.pop()  # a declaration without a body


def is_test(path):
    parts = path.parts
    return 'tests' in parts or 'benches' in parts or 'examples' in parts


def main():
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else '.')
    bad = 0
    for path in sorted(root.rglob('*.rs')):
        rel = path.relative_to(root)
        if 'target' in rel.parts or rel.parts[0].startswith('.'):
            continue
        lines = path.read_text().splitlines()
        test = is_test(rel)
        if len(lines) > FILE_LIMIT:
            print(f'{rel}: {len(lines)} lines')
            bad += 1
        in_tests = next((i for i, l in enumerate(lines) if l.startswith('#[cfg(test)]')), len(lines))
        for name, start, length in functions(lines):
            if length > FN_LIMIT:
                t = test or start > in_tests
                print(f'{rel}:{start}: fn {name} {length} lines' + (' (test)' if t else ''))
                bad += not t
    sys.exit(1 if bad else 0)


main()
