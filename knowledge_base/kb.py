"""Loading and validating the knowledge base (YAML data under knowledge_base/data/)."""

from __future__ import annotations

import importlib.resources
import json
import logging
from dataclasses import replace
from pathlib import Path
from typing import Any

from knowledge_base._fields import Reader
from knowledge_base.kb_model import (
    Exemplar,
    KnowledgeBase,
    fleet_order,
)
from knowledge_base.kb_sections import (
    exemplar_from,
    fleet_from,
    limits_from,
    listing,
    objectives_from,
    rules_from,
    tactics_from,
    unique,
)
from knowledge_base.safe_input import InputError, load_yaml, read_text

log = logging.getLogger(__name__)

__all__ = ["FleetError", "KBError", "KnowledgeBase", "builtin_kb_dir", "fleet_names", "load_kb"]

# A KB file is a few KB; 1 MiB is generous and keeps the pure-Python YAML parser quick.
MAX_KB_FILE_BYTES = 1024 * 1024
FILES = ("fleet.yaml", "limits.yaml", "rules.yaml", "objectives.yaml", "tactics.yaml")
EXEMPLAR_INDEX = "exemplars/index.yaml"
# Fleets that ship besides the paper's (data/fleets/NAME.yaml); these names mean the paper's.
FLEETS_DIR = "fleets"
PAPER_FLEET_NAMES = ("three", "paper")


class KBError(Exception):
    """A knowledge base with problems; each names the file and the key."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class FleetError(KBError):
    """The fleet chosen with `load_kb(fleet=...)` is unknown or has problems; each problem names
    the fleet file (or the name that was not found) and the field."""


def builtin_kb_dir() -> Any:
    """The built-in knowledge base directory (a Traversable: works from a wheel too)."""
    return importlib.resources.files("knowledge_base") / "data"


def fleet_names() -> list[str]:
    """The names `load_kb(fleet=...)` knows: the paper's (three, paper) and the shipped ones."""
    shipped = builtin_kb_dir() / FLEETS_DIR
    found = [f.name[: -len(".yaml")] for f in shipped.iterdir() if f.name.endswith(".yaml")]
    return [*PAPER_FLEET_NAMES, *sorted(n for n in found if n not in PAPER_FLEET_NAMES)]


def load_kb(path: str | Path | None = None, fleet: str | Path | None = None) -> KnowledgeBase:
    """Load and validate a knowledge base directory (None: the built-in one); raises KBError.

    `fleet` replaces the knowledge base's own fleet.yaml: the name of a shipped fleet (`six`,
    `nine`; `three` or `paper` for the paper's, the built-in fleet.yaml) or the path of a YAML
    file in fleet.yaml's format, validated exactly as fleet.yaml is. Problems of the fleet alone
    raise FleetError (a KBError) naming its file and field. The fleet's content is part of the
    KB's digest (under the key fleet.yaml), so the digest changes with it and
    `load_kb(fleet="three")` has the digest of `load_kb()`. A name wins over a file of the same
    name: give `./six` for such a file."""
    root = builtin_kb_dir() if path is None else Path(path)
    if path is not None and not Path(path).is_dir():
        raise KBError([f"{path}: not a knowledge-base directory"])
    fleet_file, fleet_label = _fleet_source(fleet) if fleet is not None else (None, None)
    loader = _Loader(root, fleet_file, fleet_label)
    kb = loader.load(source="<built-in>" if path is None else str(path))
    if loader.fleet_problems:  # first: the fleet is what was asked for
        raise FleetError(loader.fleet_problems)
    if loader.problems:
        raise KBError(loader.problems)
    if fleet is not None:
        kb = replace(kb, fleet_name=str(fleet))
    log.debug("loaded knowledge base %s (%s)", kb.source, kb.digest())
    return kb


def _fleet_source(fleet: str | Path) -> tuple[Any, str]:
    """The fleet file to read for `fleet` (a shipped name or a path), and how messages name it."""
    choices = f"a fleet is one of {', '.join(fleet_names())}, or a YAML file"
    name = fleet if isinstance(fleet, str) else None
    if name is not None and not name.strip():
        raise FleetError([f"an empty fleet name ({choices})"])
    if name in PAPER_FLEET_NAMES:
        return builtin_kb_dir() / "fleet.yaml", "knowledge_base/data/fleet.yaml"
    if name is not None and _is_name(name):
        shipped = builtin_kb_dir() / FLEETS_DIR / f"{name}.yaml"
        if shipped.is_file():
            return shipped, f"knowledge_base/data/{FLEETS_DIR}/{name}.yaml"
    file = Path(fleet)
    if file.is_file():
        return file, str(fleet)
    if name is not None and _is_name(name) and not file.exists():
        raise FleetError([f"unknown fleet {name!r} ({choices})"])
    what = "not a file" if file.exists() else "no such fleet file"
    raise FleetError([f"{fleet}: {what} ({choices})"])


def _is_name(text: str) -> bool:
    """A fleet name: letters, digits, - and _ (no path separator, no suffix)."""
    return bool(text) and all(c.isalnum() or c in "-_" for c in text)


class _Loader:
    def __init__(self, root: Any, fleet_file: Any = None, fleet_label: str | None = None) -> None:
        self.root = root
        self.problems: list[str] = []
        self.fleet_problems: list[str] = []  # of the fleet file given instead of fleet.yaml
        self.raw: dict[str, Any] = {}
        self.fleet_file, self.fleet_label = fleet_file, fleet_label

    def _file(self, name: str) -> Any:
        if name == "fleet.yaml" and self.fleet_file is not None:
            return self.fleet_file
        node = self.root
        for part in name.split("/"):
            node = node / part
        return node

    def read_text(self, name: str) -> str | None:
        label, sink = self._sink(name)
        node = self._file(name)
        if not (node.exists() if isinstance(node, Path) else node.is_file()):
            sink.append(f"{label}: missing (the knowledge base needs this file)")
            return None
        try:
            if isinstance(node, Path):  # bounded, so that /dev/zero or a 2 GB file cannot hang
                return read_text(node, MAX_KB_FILE_BYTES)
            return node.read_text(encoding="utf-8")  # the built-in KB inside a wheel
        except InputError as exc:
            sink.extend(f"{label}: {p}" for p in exc.problems)
        except (OSError, UnicodeDecodeError) as exc:
            sink.append(f"{label}: cannot read it: {exc}")
        return None

    def read_yaml(self, name: str) -> Any:
        text = self.read_text(name)
        if text is None:
            return None
        try:
            data = load_yaml(text)
        except InputError as exc:
            label, sink = self._sink(name)
            sink.extend(f"{label}: {p}" for p in exc.problems)
            return None
        if data is None:  # an empty document (or only comments): say so, never load nothing
            label, sink = self._sink(name)
            sink.append(f"{label}: the document: empty (the knowledge base needs its content)")
            return None
        self.raw[name] = data
        return data

    def report(self, name: str, reader: Reader) -> None:
        label, sink = self._sink(name)
        sink.extend(f"{label}: {p}" for p in reader.problems)

    def _sink(self, name: str) -> tuple[str, list[str]]:
        """How problems of `name` are named, and where they go (the chosen fleet's apart)."""
        if name == "fleet.yaml" and self.fleet_label is not None:
            return self.fleet_label, self.fleet_problems
        return name, self.problems

    def load(self, source: str) -> KnowledgeBase:
        limits = self.parse("limits.yaml", limits_from)
        fleet = self.parse("fleet.yaml", lambda r, d: fleet_from(r, d, limits))
        rules = self.parse("rules.yaml", rules_from)
        objectives = self.parse("objectives.yaml", objectives_from)
        tactics = self.parse("tactics.yaml", tactics_from)
        exemplars = self.parse(EXEMPLAR_INDEX, self._exemplars_from)
        if fleet:
            fleet = {uid: fleet[uid] for uid in fleet_order(fleet)}
        if fleet and limits:
            slowest = min(u.max_speed_mps for u in fleet.values())
            limits = replace(limits, max_speed_mps=slowest)
        canonical = json.dumps(self.raw, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
        return KnowledgeBase(
            fleet=fleet or {},
            limits=limits,  # type: ignore[arg-type]
            rules=tuple(rules or ()),
            objectives=tuple(objectives or ()),
            tactics=tuple(tactics or ()),
            exemplars=tuple(exemplars or ()),
            source=source,
            canonical=canonical,
        )

    def parse(self, name: str, build: Any) -> Any:
        data = self.read_yaml(name)
        if data is None:
            return None
        reader = Reader()
        result = build(reader, data)
        self.report(name, reader)
        return result

    def _exemplars_from(self, r: Reader, data: Any) -> list[Exemplar]:
        out = []
        for i, item in enumerate(listing(r, data)):
            ex = exemplar_from(r, item, f"[{i}]")
            if ex is None:
                continue
            text = self.read_text(f"exemplars/{ex.program_file}")
            if text is not None:
                self.raw[f"exemplars/{ex.program_file}"] = text
                out.append(replace(ex, program=text))
        unique(r, [e.id for e in out], "id")
        return out
