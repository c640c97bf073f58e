"""``zoo eval CHECKPOINT [SETTINGS] [--split S]``: a checkpoint evaluated on its recipe's reported
splits (test and ood_test), or on the splits named (val and ood_val, to choose a setting on)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from zoo.cli.metrics_table import format_metrics
from zoo.errors import UsageError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "eval", help="evaluate a checkpoint on its reported splits (test and ood_test)"
    )
    p.add_argument("checkpoint", type=Path, help="a zoo checkpoint (.ckpt)")
    p.add_argument(
        "settings",
        nargs="*",
        help="evaluation settings, e.g. task.sample_steps=5 or trainer.devices=1",
    )
    p.add_argument(
        "--split",
        action="append",
        help="evaluate this split instead (repeatable): val and ood_val to choose a setting on",
    )
    p.add_argument(
        "--json", type=Path, metavar="FILE", help="also write the metrics, as metrics.json's, here"
    )


def run(args: argparse.Namespace) -> int:
    from zoo.run_folder import write_json_atomic
    from zoo.runs import evaluate_checkpoint, is_primary_process

    settings = evaluation_settings(args.settings, ("task", "trainer"))
    result = evaluate_checkpoint(args.checkpoint, settings["task"], settings["trainer"], args.split)
    if is_primary_process():
        print(format_metrics(result))
        if args.json:
            write_json_atomic(args.json, result)
    return 0


def evaluation_settings(items: Sequence[str], sections: Sequence[str]) -> dict[str, dict]:
    """``section.key=value`` items (``task.sample_steps=5``) by section, each of ``sections``
    present; a malformed item or another section is a :class:`UsageError`."""
    from zoo.recipe import parse_value

    settings: dict[str, dict] = {section: {} for section in sections}
    for item in items:
        key, sep, value = item.partition("=")
        section, _, name = key.partition(".")
        if not sep or section not in settings or not name or "." in name:
            forms = " or ".join(f"{s}.<key>=<value>" for s in sections)
            raise UsageError(f"{item!r}: evaluation settings look like {forms}")
        settings[section][name] = parse_value(value)
    return settings
