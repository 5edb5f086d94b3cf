"""The `crf` command: a click group whose subcommands are imported only when used,
so `crf check` never pays for torch or the simulator."""

from __future__ import annotations

import importlib
import json
import sys

import click

# name -> "module:attribute". Each subcommand lives in its own module under commands/.
COMMANDS: dict[str, str] = {
    "demo": "crf_compiler.commands.demo:demo",
    "fmt": "crf_compiler.commands.fmt:fmt",
    "check": "crf_compiler.commands.check:check",
    "compile": "crf_compiler.commands.check:compile_cmd",
    "plan-show": "crf_compiler.commands.plan_show:plan_show",
    "explain": "crf_compiler.commands.explain:explain",
    "scene": "crf_compiler.commands.scene:scene",
    "plan": "crf_compiler.commands.plan:plan",
    "run": "crf_compiler.commands.run:run",
    "simulate": "crf_compiler.commands.simulate:simulate",
    "export": "crf_compiler.commands.export:export",
    "review": "crf_compiler.commands.review:review",
    "audit": "crf_compiler.commands.audit:audit",
    "bench": "crf_compiler.commands.bench:bench",
}

# Where the group keeps the command line, for a usage error under --format json.
ARGS_META = "crf.args"

# Exit codes (spec/cli.md).
EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE, EXIT_UNPROVEN = 0, 1, 2, 3


class LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(name for name in COMMANDS if self._available(name))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        target = COMMANDS.get(cmd_name)
        if target is None:
            return None
        module_name, attr = target.split(":")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("crf_compiler.commands"):
                return None  # not built yet
            raise click.ClickException(
                f"`crf {cmd_name}` needs the optional package {exc.name!r}; "
                f"install it with: pip install 'crf[all]'"
            ) from exc
        return getattr(module, attr)

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        ctx.meta[ARGS_META] = list(args)
        return super().parse_args(ctx, args)

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except click.ClickException as exc:  # a usage error: a missing file, a bad value
            if _wants_json(ctx.meta.get(ARGS_META, [])):
                message = exc.format_message()
                click.echo(json.dumps({"error": message, "problems": [message]}))
            raise

    @staticmethod
    def _available(name: str) -> bool:
        module_name = COMMANDS[name].split(":")[0]
        return importlib.util.find_spec(module_name) is not None


def _wants_json(args: list[str]) -> bool:
    """`--format json` among the arguments: stdout must then hold one JSON document, even for
    a usage error that click reports before the command runs (knowledge_base.cli_support's
    error_document does it for the errors a command reports itself)."""
    return "--format=json" in args or any(
        a == "--format" and b == "json" for a, b in zip(args, args[1:], strict=False)
    )


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="crf")
def cli() -> None:
    """crf: a verification-centric planning compiler for UAV swarms in search and rescue."""


def main(argv: list[str] | None = None) -> int:
    try:
        cli.main(args=argv, prog_name="crf", standalone_mode=True)
    except SystemExit as exc:
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else EXIT_USAGE)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
