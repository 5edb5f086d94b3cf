"""crf_compiler"""
