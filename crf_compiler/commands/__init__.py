"""The `crf` subcommands, one module each, imported lazily by `crf_compiler.cli`."""
