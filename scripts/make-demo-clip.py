#!/usr/bin/env python3
"""Synthesise the demo clip's line once with espeak-ng and write its audio and exact phoneme
timings next to the demo clip script.

Run by hand (the outputs are committed): `python3 scripts/make-demo-clip.py`. Needs Debian's
espeak-ng (libespeak-ng1). The library, not the CLI, reports phoneme events: each phoneme
starts at its event's audio position (ms) and ends at the next event, as
shared/reference/speech.md describes. Symbols are espeak-ng mnemonics; the clip declares
alphabet = "espeak" and DynaFeX maps them to visemes.
"""
import ctypes
import ctypes.util
import pathlib
import struct
import sys
import wave

TEXT = ("Oh, hello there! I am so happy to see you. "
        "Wait, what was that? I am scared. "
        "No, it is only you. I love you, my friend.")
VOICE = "en-us"
OUT = pathlib.Path(__file__).resolve().parent.parent / "assets" / "demo"

AUDIO_OUTPUT_SYNCHRONOUS = 2
INITIALIZE_PHONEME_EVENTS = 0x0001
EVENT_LIST_TERMINATED, EVENT_PHONEME, EVENT_END, EVENT_MSG_TERMINATED = 0, 7, 5, 6
CHARS_AUTO = 0


class EventId(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p), ("string", ctypes.c_char * 8)]


class Event(ctypes.Structure):
    _fields_ = [
        ("type", ctypes.c_int),
        ("unique_identifier", ctypes.c_uint),
        ("text_position", ctypes.c_int),
        ("length", ctypes.c_int),
        ("audio_position", ctypes.c_int),
        ("sample", ctypes.c_int),
        ("user_data", ctypes.c_void_p),
        ("id", EventId),
    ]


CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.POINTER(Event))


def main() -> int:
    name = ctypes.util.find_library("espeak-ng") or "libespeak-ng.so.1"
    lib = ctypes.CDLL(name)
    rate = lib.espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, None, INITIALIZE_PHONEME_EVENTS)
    if rate <= 0:
        print("espeak_Initialize failed", file=sys.stderr)
        return 1
    if lib.espeak_SetVoiceByName(VOICE.encode()) != 0:
        print(f"voice {VOICE} not found", file=sys.stderr)
        return 1
    samples: list[int] = []
    events: list[tuple[int, str]] = []

    @CALLBACK
    def on_synth(wav, n, ev):
        if wav and n > 0:
            samples.extend(wav[:n])
        i = 0
        while ev[i].type != EVENT_LIST_TERMINATED:
            if ev[i].type == EVENT_PHONEME:
                sym = bytes(ev[i].id.string).split(b"\0")[0].decode()
                events.append((ev[i].audio_position, sym))
            i += 1
        return 0

    lib.espeak_SetSynthCallback(on_synth)
    text = TEXT.encode()
    lib.espeak_Synth(text, len(text) + 1, 0, 0, 0, CHARS_AUTO, None, None)
    lib.espeak_Synchronize()

    # Pad 0.3 s of silence at both ends, as the evaluation set does.
    pad = int(0.3 * rate)
    pcm = [0] * pad + samples + [0] * pad
    total_s = len(pcm) / rate
    OUT.mkdir(parents=True, exist_ok=True)
    with wave.open(str(OUT / "demo.wav"), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(struct.pack(f"<{len(pcm)}h", *pcm))

    rows = []
    start_prev, sym_prev = 0.0, "_"
    for ms, sym in events:
        t = 0.3 + ms / 1000.0
        rows.append((start_prev, t, sym_prev))
        start_prev, sym_prev = t, sym
    rows.append((start_prev, total_s, sym_prev if sym_prev else "_"))
    # Merge empty or zero-length rows, and call pauses "_".
    out = []
    for a, b, s in rows:
        s = s.strip() or "_"
        if s.startswith("_"):
            s = "_"
        if b - a < 1e-4:
            continue
        if out and out[-1][2] == s == "_":
            out[-1] = (out[-1][0], b, s)
        else:
            out.append((a, b, s))
    with open(OUT / "demo.phonemes.tsv", "w") as f:
        f.write(f"# espeak-ng {VOICE} phoneme events for: {TEXT}\n")
        for a, b, s in out:
            f.write(f"{a:.3f}\t{b:.3f}\t{s}\n")
    print(f"wrote {OUT/'demo.wav'} ({total_s:.2f} s at {rate} Hz) and {len(out)} phonemes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
