"""Issue 20, the parser's and `crf fmt` / `crf check`'s share: one test per probe that used to
end in a traceback or a corrupted file, each with the exact code and span it must give now."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from crf_compiler.cli import cli
from dsl import format_program, parse
from dsl.ast import strip_spans
from dsl.bounds import MAX_CENTER_NESTING
from dsl.diagnostics import Diagnostic, render_human, render_json, strict_json
from dsl.source import MAX_SOURCE_BYTES, SourceError, decode_source, read_source
from dsl.span import Span

HEAD = 'mission "m"\nfleet { UAV1 as inspector }\n'


def only(text: str) -> Diagnostic:
    result = parse(text, "m.crf")
    assert result.program is None
    (d,) = result.diagnostics
    return d


def at(line: int, col: int, end_line: int, end_col: int) -> Span:
    return Span(line, col, end_line, end_col, "m.crf")


def program(text: str):
    result = parse(text, "m.crf")
    assert result.program is not None, [d.message for d in result.diagnostics]
    return result.program


# -- 1. dsl.parse never raises ------------------------------------------------------------------


def test_lone_surrogate_in_comment_is_a_diagnostic() -> None:
    d = only('mission "m" # caf\ud800\n')
    assert (d.code, d.span) == ("CRF-E002", at(1, 18, 1, 19))
    assert "U+D800" in d.message
    render_human(d, 'mission "m" # caf\ud800\n').encode("utf-8", "replace")


def test_lone_surrogate_anywhere_is_a_diagnostic() -> None:
    d = only(
        HEAD + 'task a by UAV1 { scan object "x\udfff" with scene pattern spiral altitude 9 m }\n'
    )
    assert (d.code, d.span) == ("CRF-E002", at(3, 32, 3, 33))


def _nested_centers(n: int) -> str:
    return (
        HEAD
        + "task a by UAV1 { takeoff 10 m goto "
        + "center of circle " * n
        + "base"
        + " radius 5 m" * n
        + " }\n"
    )


def test_400_nested_center_of_circle_is_a_diagnostic() -> None:
    d = only(_nested_centers(400))
    # The first `center` past the bound: 36 characters into line 3, then 17 per level.
    column = 36 + 17 * MAX_CENTER_NESTING
    assert (d.code, d.span) == ("CRF-E001", at(3, column, 3, column + len("center")))
    assert "nested" in d.message


def test_very_deep_nesting_is_a_diagnostic() -> None:
    deep = (
        HEAD
        + "constraints { avoid "
        + "rect center of " * 5_000
        + "zone"
        + " (0, 0)" * 5_000
        + " }\n"
    )
    d = only(deep)
    column = (
        len("constraints { avoid ") + 1 + len("rect center of ") * MAX_CENTER_NESTING + len("rect ")
    )
    assert (d.code, d.span) == ("CRF-E001", at(3, column, 3, column + len("center")))


def test_nesting_up_to_the_bound_parses_and_formats() -> None:
    prog = program(_nested_centers(MAX_CENTER_NESTING))
    assert strip_spans(program(format_program(prog))) == strip_spans(prog)


@pytest.mark.parametrize(
    "statement, column",
    [
        ("constraints { deadline {n} min }", 24),
        ("task a by UAV1 { takeoff {n} m }", 26),
        ("constraints { altitude UAV1 <= {n} m }", 32),
        ("task a by UAV1 { takeoff 10 m goto ({n}.5, 0) }", 37),
        ("task a by UAV1 { takeoff 10 m orbit base radius 5 m altitude 9 m laps {n} }", 71),
    ],
)
def test_quantity_of_309_digits_is_e103_at_the_number(statement: str, column: int) -> None:
    digits = "9" * 309
    d = only(HEAD + statement.replace("{n}", digits) + "\n")
    end = column + len(digits) + (2 if "{n}.5" in statement else 0)
    assert (d.code, d.span) == ("CRF-E103", at(3, column, 3, end))
    assert "outside the range" in d.message


def test_largest_finite_number_parses_and_round_trips() -> None:
    prog = program(HEAD + "constraints { deadline " + "1" * 308 + " s }\n")
    again = program(format_program(prog))
    assert strip_spans(again) == strip_spans(prog)


def test_byte_order_mark_is_accepted_with_spans_unchanged() -> None:
    text = HEAD + "task a by UAV1 { takeoff 10 m }\n"
    plain, marked = program(text), program("\ufeff" + text)
    assert marked == plain  # spans included: the mark is invisible to the user
    d = only("\ufeff" + 'mission "m"\ntask a by UAV1 { takeoff 10 }\n')
    assert (d.code, d.span) == ("CRF-E001", at(2, 26, 2, 28))


@pytest.mark.parametrize("sep", ["\f", "\r"])
def test_form_feed_or_lone_cr_before_unterminated_string_has_a_valid_span(sep: str) -> None:
    text = f'mission "m"\ntask a by UAV1 {{{sep}scan object "abc'
    d = only(text)
    # The lexer counts lines at `\n` only; the span runs from the quote to the end of that line.
    assert (d.code, d.span) == ("CRF-E002", at(2, 30, 2, 34))
    assert '  2 | task a by UAV1 { scan object "abc\n    | ' + " " * 29 + "^^^^\n" in render_human(
        d, text
    )


@pytest.mark.parametrize("sep", ["\x0b", "\x1c", "\x85", "\u2028"])
def test_line_breaks_other_than_newline_inside_unterminated_string_keep_a_valid_span(sep) -> None:
    d = only(f'mission "m"\ntask a by UAV1 {{ scan object "a{sep}b\n')
    assert (d.code, d.span) == ("CRF-E002", at(2, 30, 2, 34))


def test_unterminated_string_at_end_of_crlf_line_has_a_valid_span() -> None:
    d = only('mission "m"\r\ntask a by UAV1 { scan object "\r\n')
    assert (d.code, d.span) == ("CRF-E002", at(2, 30, 2, 31))


# -- 2. crf fmt writes only what parses back ------------------------------------------------------


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


def test_fmt_writes_numbers_in_plain_decimal(runner: CliRunner, tmp_path: Path) -> None:
    path = tmp_path / "m.crf"
    source = (
        HEAD + "task a by UAV1 { takeoff 0.0000001 m goto (9223372036854775807, "
        "-0.000000000000000000001) }\n"
    )
    path.write_text(source)
    result = runner.invoke(cli, ["fmt", str(path)])
    assert result.exit_code == 0, result.output
    out = path.read_text()
    assert "  takeoff 0.0000001 m\n" in out
    assert "  goto (9223372036854776000, -0.000000000000000000001)\n" in out
    assert strip_spans(program(out)) == strip_spans(program(source))


def test_fmt_leaves_the_file_untouched_when_its_output_would_not_parse_back(
    runner: CliRunner, tmp_path: Path, monkeypatch
) -> None:
    import crf_compiler.commands.fmt as fmt_cmd

    path = tmp_path / "m.crf"
    original = HEAD + "task a by UAV1 {   takeoff 10 m }\n"
    path.write_text(original)
    monkeypatch.setattr(fmt_cmd, "format_program", lambda p: 'mission "m"\ntakeoff 1e-07 m\n')
    result = runner.invoke(cli, ["fmt", str(path)])
    assert result.exit_code == 2
    assert path.read_text() == original
    assert result.stdout == ""
    assert len(result.stderr.strip().splitlines()) == 1
    assert "left untouched" in result.stderr


@pytest.mark.parametrize(
    "data, why",
    [
        (b"\x7fELF\x02\x01\x01\x00\x00\x00", "a binary file (NUL byte at offset 7)"),
        (b'mission "caf\xe9"\n', "not UTF-8 text (byte 0xe9 at offset 12)"),
    ],
)
def test_fmt_binary_or_non_utf8_file_is_a_one_line_error(runner, tmp_path, data, why) -> None:
    path = tmp_path / "bad.crf"
    path.write_bytes(data)
    result = runner.invoke(cli, ["fmt", str(path)])
    assert result.exit_code == 1
    assert result.stderr == f"error: cannot read {path}: {why}\n"
    assert path.read_bytes() == data


def test_fmt_formats_the_other_files_and_exits_with_the_worst_code(runner, tmp_path) -> None:
    bad, good = tmp_path / "bad.crf", tmp_path / "good.crf"
    bad.write_bytes(b"\0")
    good.write_text('mission   "m"\n')
    result = runner.invoke(cli, ["fmt", str(bad), str(good)])
    assert result.exit_code == 1
    assert good.read_text() == 'mission "m"\n'


# -- 3. input files are read with a bound ---------------------------------------------------------


def test_read_source_stops_at_the_size_bound() -> None:
    with pytest.raises(SourceError, match=r"^larger than 1 MiB$"):
        read_source(Path("/dev/zero"))
    assert decode_source(b"#" * MAX_SOURCE_BYTES) == "#" * MAX_SOURCE_BYTES


@pytest.mark.parametrize("command", ["check", "fmt"])
def test_dev_zero_is_a_one_line_error(runner: CliRunner, command: str) -> None:
    result = runner.invoke(cli, [command, "/dev/zero"])
    assert result.exit_code == 1
    assert result.stderr == "error: cannot read /dev/zero: larger than 1 MiB\n"


def test_check_binary_file_is_a_one_line_error(runner: CliRunner, tmp_path: Path) -> None:
    path = tmp_path / "bad.crf"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00")
    result = runner.invoke(cli, ["check", str(path)])
    assert result.exit_code == 1
    assert result.stderr == f"error: cannot read {path}: a binary file (NUL byte at offset 8)\n"


# -- 4. JSON output is strict -----------------------------------------------------------------------


class _NanVerification:
    verdict, diagnostics, plan = "invalid", (), None

    def to_json(self) -> dict:
        return {
            "verdict": "invalid",
            "stats": {"duration_s": float("nan"), "check_ms": float("inf")},
            "diagnostics": [{"counterexample": {"value": float("-inf"), "limit": 400.0}}],
        }


def test_check_json_output_is_strict_json(capsys) -> None:
    from crf_compiler.commands.check import report

    report(_NanVerification(), "", "json", False)
    doc = json.loads(capsys.readouterr().out, parse_constant=pytest.fail)
    assert doc["stats"] == {"duration_s": None, "check_ms": None}
    assert doc["diagnostics"][0]["counterexample"] == {"value": None, "limit": 400.0}


def test_render_json_of_diagnostics_is_strict_json() -> None:
    from dsl.diagnostics import Counterexample

    d = Diagnostic(
        "CRF-E401",
        "far",
        at(1, 1, 1, 2),
        counterexample=Counterexample(t_s=float("nan"), value=float("inf"), limit=1.0),
    )
    doc = json.loads(render_json([d]), parse_constant=pytest.fail)
    assert doc[0]["counterexample"] == {"t_s": None, "value": None, "limit": 1.0}
    assert strict_json({"x": [float("nan"), 1.5]}, indent=None) == '{"x": [null, 1.5]}'
