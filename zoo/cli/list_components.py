"""``zoo list [PATTERN]``: registered components and plugins, without importing them (no torch)."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("list", help="list registered components and plugins")
    p.add_argument("pattern", nargs="?", default="*", help='fnmatch pattern, e.g. "denoiser/*"')
    p.add_argument(
        "--kinds", action="store_true", help="list the kinds instead: zoo's and the plugins'"
    )


def run(args: argparse.Namespace) -> int:
    from zoo.registry import kind_registries, list_entries

    if args.kinds:
        rows = [(r.kind, r.source, r.base) for r in kind_registries()]
        width = max(len(k) for k, _, _ in rows)
        source_width = max(len(s) for _, s, _ in rows)
        for kind, source, base in rows:
            print(f"{kind:<{width}}  {source:<{source_width}}  {base}".rstrip())
        return 0
    entries = list_entries(args.pattern)
    if not entries:
        print(f"no component matches {args.pattern!r}")
        return 0
    width = max(len(e.full_name) for e in entries)
    source_width = max(len(e.source) for e in entries)
    for e in entries:
        print(f"{e.full_name:<{width}}  {e.source:<{source_width}}  {e.target}")
    return 0
