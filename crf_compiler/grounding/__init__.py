"""Grounding: an operator's words, marks and the scene to an Intent (or one question).

Entry points: `rules.RulesGrounder(kb).ground(context)` (offline) and
`llm_grounder.LlmGrounder(client, kb).ground(context)`; every grounder's intent is then
checked against the scene by `places.check_intent`. Feedback on a plan becomes constraints
through `feedback.apply_feedback`. Imports flow one way:
text -> places -> constraints -> rules / llm_grounder / feedback.
"""
