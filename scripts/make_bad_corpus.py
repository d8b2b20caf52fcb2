#!/usr/bin/env python3
"""Writes the bad-input corpus of tests/data/bad/ (photo/, landmarks/, sequence/, speech/): inputs a
hostile but realistic user gives, each of which facefit must refuse with one line naming the
file. tests/bad_inputs.rs runs every file through the real binary. Rerun after changing the
cases: python3 scripts/make_bad_corpus.py (needs Pillow for the JPEG cases)."""
import copy, io, json, os, struct, zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BAD = ROOT / "tests/data/bad"


def write(kind, name, data):
    d = BAD / kind
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data if isinstance(data, bytes) else data.encode())


def chunk(tag, body):
    return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body))


def png(w, h, idat=b"", crc_ok=True):
    ihdr = chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    if not crc_ok:
        ihdr = ihdr[:-4] + b"\0\0\0\0"
    return b"\x89PNG\r\n\x1a\n" + ihdr + (chunk(b"IDAT", idat) if idat else b"") + chunk(b"IEND", b"")


def photos():
    from PIL import Image
    img = Image.new("RGB", (64, 80))
    img.putdata([((x * 7) % 256, (y * 5) % 256, (x * y) % 256) for y in range(80) for x in range(64)])
    buf = io.BytesIO()
    img.save(buf, "PNG")
    good_png = buf.getvalue()
    buf = io.BytesIO()
    img.save(buf, "JPEG")
    jpg = buf.getvalue()
    cases = {
        "empty.png": b"",
        "text.png": "this is not a photo\n",
        "truncated.png": good_png[:200],
        "half.png": good_png[: len(good_png) // 2],
        "truncated.jpg": jpg[: len(jpg) // 2],
        "soi-only.jpg": b"\xff\xd8\xff",
        "no-end-marker.jpg": jpg[:-2],
        "bomb-100000x100000.png": png(100000, 100000),
        "bomb-2e9-wide.png": png(2_000_000_000, 1),
        "zero-size.png": png(0, 0),
        "bad-crc.png": png(64, 64, crc_ok=False),
        "no-idat.png": png(64, 64),
        "garbage-idat.png": png(64, 64, idat=b"\x00" * 50),
        "bmp-named.png": b"BM" + b"\0" * 60,
        "pdf-named.jpg": "%PDF-1.4\n%\xe2\xe3\n1 0 obj\n",
        "random.jpg": bytes((i * 2654435761 >> 13) & 0xFF for i in range(4096)),
        "utf16.png": "\ufeffnot a photo".encode("utf-16"),
        "png-sig-only.png": b"\x89PNG\r\n\x1a\n",
        "webp-named.png": b"RIFF\x24\0\0\0WEBPVP8 " + b"\0" * 24,
    }
    for name, data in cases.items():
        write("photo", name, data)


def landmarks():
    truth = json.loads((ROOT / "data/samples/s001/truth.json").read_text())
    base = {k: truth[k] for k in ["format", "version", "scheme", "subject", "views", "points"]}
    for v in base["views"].values():
        v.pop("sha256", None)

    def mut(name, f):
        d = copy.deepcopy(base)
        f(d)
        write("landmarks", name, json.dumps(d, indent=1))

    raw = {
        "empty.json": "",
        "open-brace.json": "{",
        "array.json": "[]",
        "null.json": "null",
        "string.json": '"landmarks"',
        "object-empty.json": "{}",
        "trailing-garbage.json": json.dumps(base) + " ]",
        "comment.json": "// points\n" + json.dumps(base),
        "deep-nesting.json": "[" * 5000 + "]" * 5000,
        "not-utf8.json": b'{"format": "facefit-landmarks\xff\xfe"}',
        "number-1e400.json": json.dumps(base).replace('"version": 1', '"version": 1e400'),
    }
    for name, data in raw.items():
        write("landmarks", name, data)
    pt = "pronasale"
    mut("wrong-format.json", lambda d: d.update(format="facefit-model"))
    mut("version-2.json", lambda d: d.update(version=2))
    mut("version-string.json", lambda d: d.update(version="1"))
    mut("wrong-scheme.json", lambda d: d.update(scheme="dlib-68"))
    mut("no-views.json", lambda d: d.pop("views"))
    mut("views-array.json", lambda d: d.update(views=[]))
    mut("width-zero.json", lambda d: d["views"]["front"].update(width=0))
    mut("width-negative.json", lambda d: d["views"]["front"].update(width=-5))
    mut("width-fraction.json", lambda d: d["views"]["front"].update(width=1.5))
    mut("width-1e20.json", lambda d: d["views"]["front"].update(width=1e20))
    mut("height-string.json", lambda d: d["views"]["front"].update(height="1000"))
    mut("image-empty.json", lambda d: d["views"]["front"].update(image=""))
    mut("side-no-facing.json", lambda d: d["views"]["side"].pop("facing"))
    mut("side-facing-up.json", lambda d: d["views"]["side"].update(facing="up"))
    mut("points-array.json", lambda d: d.update(points=[]))
    mut("unknown-point.json", lambda d: d["points"].update({"left.earlobe": d["points"][pt]}))
    mut("x-1e308.json", lambda d: d["points"][pt]["front"].update(x=1e308))
    mut("x-negative.json", lambda d: d["points"][pt]["front"].update(x=-3.5))
    mut("y-past-height.json", lambda d: d["points"][pt]["front"].update(y=1000.5))
    mut("x-string.json", lambda d: d["points"][pt]["front"].update(x="512"))
    mut("x-missing.json", lambda d: d["points"][pt]["front"].pop("x"))
    mut("confidence-1.5.json", lambda d: d["points"][pt]["front"].update(source="auto", confidence=1.5))
    mut("confidence-on-manual.json", lambda d: d["points"][pt]["front"].update(source="manual", confidence=0.5))
    mut("no-source.json", lambda d: d["points"][pt]["front"].pop("source"))
    mut("bad-source.json", lambda d: d["points"][pt]["front"].update(source="guess"))
    mut("hidden-with-x.json", lambda d: d["points"][pt].update(front={"hidden": True, "x": 3}))
    mut("undeclared-view.json", lambda d: d["views"].pop("side"))
    mut("subject-number.json", lambda d: d.update(subject=7))
    text = json.dumps(base, indent=1)
    write("landmarks", "duplicate-key.json", text.replace('"subject": "s001"', '"subject": "s001", "subject": "s002"', 1))


def sequences():
    base = json.loads((ROOT / "data/sequences/greeting.json").read_text())

    def mut(name, f):
        d = copy.deepcopy(base)
        f(d)
        write("sequence", name, json.dumps(d, indent=1))

    for name, data in {
        "empty.json": "",
        "open-brace.json": "{",
        "null.json": "null",
        "deep-nesting.json": "[" * 5000 + "]" * 5000,
    }.items():
        write("sequence", name, data)
    k = base["keyframes"]
    mut("wrong-format.json", lambda d: d.update(format="facefit-landmarks"))
    mut("fps-zero.json", lambda d: d.update(fps=0))
    mut("fps-1e300.json", lambda d: d.update(fps=1e300))
    mut("fps-negative.json", lambda d: d.update(fps=-25))
    mut("no-keyframes.json", lambda d: d.update(keyframes=[]))
    mut("keyframes-object.json", lambda d: d.update(keyframes={}))
    mut("time-negative.json", lambda d: d["keyframes"][0].update(time=-1))
    mut("time-out-of-order.json", lambda d: d["keyframes"][2].update(time=0.1))
    mut("time-1e300.json", lambda d: d["keyframes"][-1].update(time=1e300))
    mut("unknown-expression.json", lambda d: d["keyframes"][1].update(expression="smirk"))
    mut("weight-1e300.json", lambda d: d["keyframes"][1].update(weight=1e300))
    mut("weight-negative.json", lambda d: d["keyframes"][1].update(weight=-1))
    mut("contraction-1e300.json", lambda d: d["keyframes"][1].update(contractions={"left.frontalis_major": 1e300}))
    mut("contraction-string.json", lambda d: d["keyframes"][1].update(contractions={"left.frontalis_major": "lots"}))
    mut("unknown-muscle.json", lambda d: d["keyframes"][1].update(contractions={"left.biceps": 0.5}))


TEXTGRID = """File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 0.6
tiers? <exists>
size = 1
item []:
    item [1]:
        class = "IntervalTier"
        name = "phones"
        xmin = 0
        xmax = 0.6
        intervals: size = 3
        intervals [1]:
            xmin = 0
            xmax = 0.2
            text = "M"
        intervals [2]:
            xmin = 0.2
            xmax = 0.4
            text = "AA1"
        intervals [3]:
            xmin = 0.4
            xmax = 0.6
            text = "P"
"""


def speech():
    tsv = "0.00\tX\n0.20\tA\n0.35\tD\n0.60\tX\n"
    phones = "0.0\t0.2\tsil\n0.2\t0.35\tM\n0.35\t0.6\tAA1\n"
    cues = [{"start": 0.0, "end": 0.2, "value": "X"}, {"start": 0.2, "end": 0.5, "value": "D"}]

    def rhubarb_json(cs):
        return json.dumps({"metadata": {"soundFile": "a.wav"}, "mouthCues": cs}, indent=1)

    for name, data in {
        "empty.tsv": "",
        "only-comments.tsv": "# nothing here\n\n",
        "words.txt": "hello there, how are you\n",
        "not-utf8.tsv": b"0.00\tX\n0.20\t\xff\xfe\x00A\n",
        "utf16-odd-surrogate.TextGrid": b"\xff\xfe" + "File type".encode("utf-16-le") + b"\x00\xd8",
        "unknown-shape.tsv": tsv.replace("\tD", "\tQ"),
        "lowercase-shape.tsv": tsv.replace("\tD", "\td"),
        "out-of-order.tsv": "0.00\tX\n0.50\tA\n0.30\tD\n",
        "repeated-time.tsv": "0.00\tX\n0.20\tA\n0.20\tD\n",
        "nan-time.tsv": tsv.replace("0.35", "NaN"),
        "inf-time.tsv": tsv.replace("0.60", "inf"),
        "negative-time.tsv": tsv.replace("0.00", "-0.50"),
        "time-word.tsv": tsv.replace("0.35", "soon"),
        "time-1e300.tsv": tsv.replace("0.60", "1e300"),
        "beyond-600s.tsv": tsv.replace("0.60", "600.5"),
        "three-fields.tsv": tsv.replace("0.35\tD", "0.35\tD\textra"),
        "one-field.tsv": tsv.replace("0.35\tD", "0.35"),
        "unknown-phoneme.phones": phones.replace("AA1", "QQ1"),
        "overlap.phones": phones.replace("0.35\t0.6", "0.3\t0.6"),
        "zero-length.phones": phones.replace("0.35\t0.6", "0.35\t0.35"),
        "end-before-start.phones": phones.replace("0.35\t0.6", "0.35\t0.1"),
        "nan-end.phones": phones.replace("0.35\t0.6", "0.35\tnan"),
        "negative-start.phones": phones.replace("0.0\t0.2", "-1\t0.2"),
        "open-brace.json": "{",
        "no-mouth-cues.json": json.dumps({"metadata": {}}),
        "cues-object.json": json.dumps({"mouthCues": {}}),
        "empty-cues.json": rhubarb_json([]),
        "string-time.json": rhubarb_json([{"start": "soon", "end": 0.2, "value": "X"}]),
        "huge-time.json": rhubarb_json([{"start": 0, "end": 1e300, "value": "X"}]),
        "number-value.json": rhubarb_json([{"start": 0, "end": 0.2, "value": 7}]),
        "unknown-shape.json": rhubarb_json([cues[0], dict(cues[1], value="Z")]),
        "overlap.json": rhubarb_json([cues[0], dict(cues[1], start=0.1)]),
        "out-of-order.json": rhubarb_json([cues[1], cues[0]]),
        "negative-start.json": rhubarb_json([dict(cues[0], start=-0.2)]),
        "deep-nesting.json": "{\"mouthCues\": " + "[" * 5000 + "]" * 5000 + "}",
        "no-phones-tier.TextGrid": TEXTGRID.replace('"phones"', '"words"'),
        "point-tier-phones.TextGrid": TEXTGRID.replace('"IntervalTier"', '"TextTier"'),
        "cut-short.TextGrid": TEXTGRID[: TEXTGRID.index('text = "AA1"')],
        "bad-number.TextGrid": TEXTGRID.replace("xmax = 0.4", "xmax = 0.4.1"),
        "huge-count.TextGrid": TEXTGRID.replace("intervals: size = 3", "intervals: size = 99999999999"),
        "text-for-time.TextGrid": TEXTGRID.replace("xmin = 0.2", 'xmin = "soon"'),
        "unterminated-text.TextGrid": TEXTGRID.replace('text = "P"', 'text = "P'),
        "overlap.TextGrid": TEXTGRID.replace("xmin = 0.4", "xmin = 0.3"),
        "unknown-phoneme.TextGrid": TEXTGRID.replace('"AA1"', '"Q"'),
        "nan-time.TextGrid": TEXTGRID.replace("xmax = 0.4", "xmax = nan"),
        "wrong-class.TextGrid": TEXTGRID.replace('"TextGrid"', '"Pitch"'),
    }.items():
        write("speech", name, data)


if __name__ == "__main__":
    photos()
    landmarks()
    sequences()
    speech()
    n = sum(1 for _ in BAD.rglob("*") if _.is_file())
    print(f"{n} files in {BAD.relative_to(ROOT)}")
