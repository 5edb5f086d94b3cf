"""The LLM-CRF pipeline and everything around it: context, grounding, planning, repair, feedback,
LLM clients, operator review, benchmarks and the `crf` command."""
