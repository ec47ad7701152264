"""Seed corpus for the firmware fuzzer from the shared protocol vectors.

usage: python3 make_seeds.py vectors.json OUTDIR

One file per vector frame (good, bad, empty), plus a few short sessions of
several frames, so the fuzzer starts from inputs that reach deep into the
command core.
"""

import json
import sys
from pathlib import Path


def main(src, dst):
    v = json.loads(Path(src).read_text(encoding="utf-8"))
    out = Path(dst)
    out.mkdir(parents=True, exist_ok=True)
    frames = [bytes.fromhex(c["hex"]) for c in v["commands"]]
    frames += [bytes.fromhex(b["hex"]) for b in v["bad_frames"]]
    frames += [bytes.fromhex(e["hex"]) for e in v["empty_lines"]]
    for i, data in enumerate(frames):
        (out / f"frame_{i:03d}").write_bytes(data)
    good = [bytes.fromhex(c["hex"]) for c in v["commands"]]
    sessions = [good[:6], good[3:12], good[10:], good[::3], [good[3], good[3], good[13]]]
    for i, parts in enumerate(sessions):
        (out / f"session_{i:02d}").write_bytes(b"".join(parts))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    main(sys.argv[1], sys.argv[2])
