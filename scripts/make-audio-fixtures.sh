#!/usr/bin/env bash
# Makes the small audio fixtures of the decoder tests (run by hand; the files are committed):
# a 0.5 s, 440 Hz tone at 22.05 kHz stereo as FLAC, Ogg Vorbis and MP3.
# Needs sox (with FLAC and Vorbis) and lame: apt-get install sox libsox-fmt-all lame
set -euo pipefail
cd "$(dirname "$0")/../tests/data/audio"
sox -n -r 22050 -c 2 -b 16 tone.wav synth 0.5 sine 440 vol 0.5
sox tone.wav tone.flac
sox tone.wav -C 3 tone.ogg
lame --quiet -b 64 tone.wav tone.mp3
rm tone.wav
ls -l tone.*
