"""Turn the shared protocol vectors (firmware/protocol/vectors.json) into a C++ include.

usage: python3 gen_vectors.py vectors.json vectors.inc

The firmware's host tests (test_protocol.cpp) include the output, so the C++
codec is checked against exactly the frames the Python codec is checked
against. Byte strings are written as escaped C literals with their length
(they may hold NUL and other binary bytes).
"""

import json
import sys


def c_bytes(data: bytes) -> str:
    return '"' + "".join(f"\\x{b:02x}" for b in data) + '"'


def c_text(text: str) -> str:
    return c_bytes(text.encode("ascii"))


def main(src, dst):
    with open(src, encoding="utf-8") as fh:
        v = json.load(fh)
    if v.get("version") != 1:
        raise SystemExit(f"{src}: protocol version {v.get('version')!r}, these tests know version 1")
    out = ["// generated from firmware/protocol/vectors.json by test/gen_vectors.py: do not edit", ""]
    out.append(f"static const int VEC_MAX_LINE = {int(v['max_line'])};")
    out.append("static const CrcVector CRC_VECTORS[] = {")
    for s in v["crc"]["samples"]:
        data = s["input"].encode("ascii")
        out.append(f"    {{{c_bytes(data)}, {len(data)}, {int(s['crc'])}}},")
    out.append("};")
    out.append("static const GoodFrameVector GOOD_FRAMES[] = {")
    for c in v["commands"]:
        data = bytes.fromhex(c["hex"])
        args = list(c["args"]) + [""] * (3 - len(c["args"]))
        if len(c["args"]) > 3:
            raise SystemExit(f"{src}: command vector {c['name']!r} has more than 3 arguments")
        out.append(f"    {{{c_text(c['name'])}, {c_bytes(data)}, {len(data)}, {int(c['seq'])}, {int(c['crc'])}, "
                   f"{c_text(c['command'])}, {len(c['args'])}, {{{', '.join(c_text(a) for a in args)}}}}},")
    out.append("};")
    out.append("static const BadFrameVector BAD_FRAMES[] = {")
    for b in v["bad_frames"]:
        data = bytes.fromhex(b["hex"])
        out.append(f"    {{{c_text(b['name'])}, {c_bytes(data)}, {len(data)}, {int(b['error'])}, {c_text(b['word'])}, "
                   f"{int(b['seq'])}, {c_text(b['reply'])}}},")
    out.append("};")
    out.append("static const ReplyVector REPLIES[] = {")
    for r in v["replies"]:
        fields = list(r["fields"])
        if len(fields) > 24:
            raise SystemExit(f"{src}: reply vector {r['name']!r} has more than 24 fields")
        padded = fields + [""] * (24 - len(fields))
        out.append(f"    {{{c_text(r['name'])}, {c_text(r['line'])}, {int(r['seq'])}, {len(fields)}, "
                   f"{{{', '.join(c_text(f) for f in padded)}}}}},")
    out.append("};")
    out.append("static const EmptyLineVector EMPTY_LINES[] = {")
    for e in v["empty_lines"]:
        data = bytes.fromhex(e["hex"])
        out.append(f"    {{{c_text(e['name'])}, {c_bytes(data)}, {len(data)}}},")
    out.append("};")
    with open(dst, "w", encoding="ascii") as fh:
        fh.write("\n".join(out) + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    main(sys.argv[1], sys.argv[2])
