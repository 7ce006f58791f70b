#!/usr/bin/env python3
"""make_speech: real speech for the tests, from a Debian package.

The tests that talk to the daemon need real human speech, and a fresh clone has
none of its own: ../shared/data is not there. Debian's pocketsphinx-testdata
(installed by `./setup.sh test`) ships five public-domain LibriVox recordings
(Sense and Sensibility, chapter 1; 16 kHz mono PCM16, 3-7 s each). This joins
them, 0.4 s of silence apart, into one recording of about 26 s and writes an
RTTM of it as a conversation of two speakers taking turns (A reads clips 1, 3,
5; B reads 2, 4), for the load tool's --conversation.

    make_speech.py OUT.wav OUT.rttm

Without the package it writes both files empty (and says so): the tests that
need them then skip with the reason (fail under CI=true) instead of the whole
build failing. Owned by the tests; the outputs live in the build directory.
"""
import os
import sys
import wave

SOURCE = "/usr/share/pocketsphinx/test/data/librivox"
CLIPS = ["0870", "0880", "0890", "0920", "0930"]
RATE = 16000
GAP_S = 0.4


def write_atomic(path, data):
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def main(out_wav, out_rttm):
    paths = [f"{SOURCE}/sense_and_sensibility_01_austen_64kb-{c}.wav" for c in CLIPS]
    missing = [p for p in paths if not os.path.exists(p)]
    if missing:
        print(f"make_speech: {missing[0]} is missing (apt-get install pocketsphinx-testdata); "
              "the speech tests will skip", file=sys.stderr)
        write_atomic(out_wav, b"")
        write_atomic(out_rttm, b"")
        return 0
    gap = b"\0\0" * int(GAP_S * RATE)
    frames, rows, t = [], [], 0.0
    for i, p in enumerate(paths):
        with wave.open(p, "rb") as w:
            if (w.getframerate(), w.getnchannels(), w.getsampwidth()) != (RATE, 1, 2):
                sys.exit(f"make_speech: {p}: not 16 kHz mono PCM16")
            pcm = w.readframes(w.getnframes())
        frames.append(gap + pcm)
        t += GAP_S
        dur = len(pcm) / 2 / RATE
        rows.append(f"SPEAKER librivox 1 {t:.3f} {dur:.3f} <NA> <NA> {'AB'[i % 2]} <NA> <NA>\n")
        t += dur
    frames.append(gap)
    tmp = out_wav + ".tmp"
    with wave.open(tmp, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(RATE)
        w.writeframes(b"".join(frames))
    os.replace(tmp, out_wav)
    write_atomic(out_rttm, "".join(rows).encode())
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: make_speech.py OUT.wav OUT.rttm")
    sys.exit(main(sys.argv[1], sys.argv[2]))
