"""Plan hashes of every example and golden mission on a few generated scenes.

A refactor must leave every plan byte-identical; a change that means to alter plans says so by
regenerating the snapshot:

    .venv/bin/python -m tests.plan_snapshot --write

`tests/verifier/test_plan_snapshot.py` compares the current compiler against the stored file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from verifier import verify

ROOT = Path(__file__).resolve().parent.parent  # the checkout
SNAPSHOT = ROOT / "tests" / "data" / "plan_snapshot.json"
SEEDS = (0, 4, 7, 11, 12)


def missions() -> list[Path]:
    golden = sorted((ROOT / "tests" / "data" / "missions").glob("plan-*.crf"))
    return sorted((ROOT / "examples").glob("*.crf")) + golden


def entry(path: Path, seed: int, kb) -> dict:
    """The verdict, the error and warning codes and the plan hash of one mission on one scene."""
    v = verify(path.read_text(), path.name, generate_scene(seed), kb)
    return {
        "verdict": v.verdict,
        "codes": sorted({d.code for d in v.diagnostics}),
        "plan": v.plan.digest() if v.plan is not None else None,
    }


def key(path: Path, seed: int) -> str:
    return f"{path.parent.name}/{path.name}@{seed}"


def snapshot(seeds=SEEDS, paths=None) -> dict[str, dict]:
    kb = load_kb()
    return {key(p, s): entry(p, s, kb) for p in (paths or missions()) for s in seeds}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="store the snapshot")
    args = ap.parse_args(argv)
    snap = snapshot()
    if args.write:
        SNAPSHOT.write_text(json.dumps(snap, indent=1, sort_keys=True) + "\n")
        print(f"wrote {len(snap)} entries to {SNAPSHOT}")
        return 0
    stored = json.loads(SNAPSHOT.read_text())
    changed = sorted(k for k in snap if stored.get(k) != snap[k])
    for k in changed:
        print(f"{k}: {stored.get(k)} -> {snap[k]}")
    print(f"{len(snap) - len(changed)} of {len(snap)} entries unchanged")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
