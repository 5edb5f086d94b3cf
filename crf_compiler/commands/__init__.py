"""crf_compiler/commands"""
