"""Offline speech to text on audio spoken by espeak-ng."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from crf_compiler.grounding.voice import VoiceError, transcribe

COMMAND = "Map the disaster zone, then search it for survivors with thermal imaging"


def test_spoken_command_is_transcribed(tmp_path):
    pytest.importorskip("faster_whisper", reason="the voice extra is not installed")
    if shutil.which("espeak-ng") is None:
        pytest.skip("espeak-ng is missing: apt-get install -y espeak-ng")
    wav = tmp_path / "command.wav"
    subprocess.run(["espeak-ng", "-s", "120", "-w", str(wav), COMMAND], check=True)
    text = transcribe(wav).text.lower()
    for word in ("map", "disaster", "zone", "search", "surviv", "thermal", "imaging"):
        assert word in text, (word, text)


def test_missing_audio_is_a_clear_error(tmp_path):
    with pytest.raises(VoiceError, match="does not exist"):
        transcribe(tmp_path / "none.wav")


def test_unreadable_audio_is_a_clear_error(tmp_path):
    pytest.importorskip("faster_whisper", reason="the voice extra is not installed")
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"not audio at all")
    with pytest.raises(VoiceError, match="cannot transcribe"):
        transcribe(bad)
