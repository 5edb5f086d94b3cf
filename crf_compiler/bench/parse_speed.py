"""Parser speed: the example missions, and a generated program with 1,000 tasks."""

from __future__ import annotations

from pathlib import Path

from crf_compiler.bench.timing import median_ms
from dsl import format_program, parse

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def big_program(tasks: int) -> str:
    """A syntactically rich program with this many tasks (four UAV roles cycling)."""
    lines = [
        'mission "big"',
        "",
        "fleet {",
        "  UAV1 as inspector",
        "  UAV2 as searcher",
        "  UAV3 as relay",
        "}",
        "",
        "constraints {",
        "  link UAV1 -- UAV3 <= 400 m",
        "  altitude UAV2 >= 60 m over unmapped",
        "  cover zone with scene >= 95%",
        "}",
    ]
    uavs = ("UAV1", "UAV2", "UAV3")
    for i in range(tasks):
        after = f" after t{i - 1}.done and time >= {i} s" if i else ""
        lines += [
            "",
            f"task t{i} by {uavs[i % 3]}{after} {{",
            "  takeoff 60 m",
            f"  goto ({i % 900}, {i % 700}) altitude 60 m speed 9 m/s",
            "  scan sector A with scene pattern lawnmower altitude 100 m spacing 150 m",
            "  orbit center of zone radius 50 m altitude 80 m laps 2 with scene",
            "  hold 10 s",
            "  return",
            "}",
        ]
    return "\n".join(lines) + "\n"


def run(repeats: int = 5) -> dict:
    """Medians in ms: parsing every example, and parsing / formatting the 1,000-task program."""
    texts = [(p.name, p.read_text()) for p in sorted(EXAMPLES.glob("*.crf"))]
    big = big_program(1000)
    program = parse(big, "big.crf").program
    assert program is not None
    examples_ms = median_ms(lambda: [parse(t, n) for n, t in texts], repeats)
    big_ms = median_ms(lambda: parse(big, "big.crf"), repeats)
    fmt_ms = median_ms(lambda: format_program(program), repeats)
    return {
        "examples": len(texts),
        "examples_total_ms": round(examples_ms, 2),
        "per_example_ms": round(examples_ms / max(1, len(texts)), 2),
        "big_tasks": 1000,
        "big_lines": big.count("\n"),
        "big_parse_ms": round(big_ms, 1),
        "big_format_ms": round(fmt_ms, 1),
        "big_lines_per_s": round(big.count("\n") / (big_ms / 1000.0)),
    }
