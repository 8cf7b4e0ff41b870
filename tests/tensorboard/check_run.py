#!/usr/bin/python3
"""An independent reader of an itorl run's TensorBoard stream (run/tb/events.out.tfevents.*).

Debian's python3-protobuf parses each Event with tests/tensorboard/event.proto (compiled by
protoc into a temporary folder); python3-crc32c checks both masked CRC-32Cs of every record.
Then the stream is held against the run's own files:
  - the first record is the file version, "brain.Event:2";
  - every scalar event's step is a metrics.csv row and every row has one event, each step once;
  - every metrics.csv value (not NaN) equals the scalar under its tag (docs/tensorboard.md);
  - the config text is config.json;
  - with --images N: N evaluations drew the episode picture (and, --attention, its attention
    map) as PNGs of the size their header says.
usage: check_run.py RUN [--images N] [--attention]
"""
import argparse
import csv
import glob
import json
import math
import os
import struct
import subprocess
import sys
import tempfile

import crc32c

HERE = os.path.dirname(os.path.abspath(__file__))


def fail(message):
    sys.exit("check_run.py: " + message)


def schema():
    out = tempfile.mkdtemp(prefix="itorl_tb_")
    subprocess.run(["protoc", "--python_out=" + out, "-I", HERE,
                    os.path.join(HERE, "event.proto")], check=True)
    sys.path.insert(0, out)
    import event_pb2  # noqa: E402 (generated just now)
    return event_pb2


def masked(data):
    crc = crc32c.crc32c(data)
    return ((((crc >> 15) | (crc << 17)) & 0xFFFFFFFF) + 0xA282EAD8) & 0xFFFFFFFF


def records(path):
    data = open(path, "rb").read()
    at = 0
    while at < len(data):
        if len(data) - at < 12:
            fail(f"{path}: a record cut short at byte {at}")
        header = data[at:at + 8]
        (length,) = struct.unpack("<Q", header)
        (length_crc,) = struct.unpack("<I", data[at + 8:at + 12])
        if length_crc != masked(header):
            fail(f"{path}: byte {at}: the length's CRC does not match")
        payload = data[at + 12:at + 12 + length]
        if len(payload) != length or len(data) < at + 16 + length:
            fail(f"{path}: a record cut short at byte {at}")
        (payload_crc,) = struct.unpack("<I", data[at + 12 + length:at + 16 + length])
        if payload_crc != masked(payload):
            fail(f"{path}: byte {at}: the payload's CRC does not match")
        yield payload
        at += 16 + length


def tag(column, algorithm):
    """docs/tensorboard.md: the tag of a metrics.csv column."""
    if column.startswith("success_"):
        return "eval/" + column[len("success_"):]
    if column.endswith("_loss"):
        return "loss/" + column[:-len("_loss")]
    if column in ("env_steps_per_s", "updates_per_s"):
        return "speed/" + column
    if column == "train_success":
        return "train/success"
    if column in ("updates", "episodes", "elapsed_s"):
        return "train/" + column
    return algorithm + "/" + column


def png_size(data):
    if data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
        fail("an image is not a PNG")
    return struct.unpack(">II", data[16:24])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("run")
    parser.add_argument("--images", type=int, default=0)
    parser.add_argument("--attention", action="store_true")
    args = parser.parse_args()
    files = sorted(glob.glob(os.path.join(args.run, "tb", "events.out.tfevents.*")))
    if len(files) != 1:
        fail(f"expected one event file in {args.run}/tb, found {files}")
    pb = schema()
    events = []
    for payload in records(files[0]):
        e = pb.Event()
        e.ParseFromString(payload)
        events.append(e)
    if not events or events[0].file_version != "brain.Event:2":
        fail("the first record is not the file version brain.Event:2")

    config = json.load(open(os.path.join(args.run, "config.json")))
    algorithm = "bc" if config["method"] == "trans_bc" else "sac"
    scalars, texts, images = {}, [], {}
    for e in events[1:]:
        if e.WhichOneof("what") != "summary":
            fail(f"step {e.step}: an event without a summary")
        values = e.summary.value
        if values and values[0].WhichOneof("value") == "simple_value":
            if e.step in scalars:
                fail(f"step {e.step}: scalars written twice")
            scalars[e.step] = {v.tag: v.simple_value for v in values}
        for v in values:
            kind = v.WhichOneof("value")
            if kind == "tensor" and v.metadata.plugin_data.plugin_name == "text":
                texts.append((v.tag, v.tensor.string_val[0].decode()))
            elif kind == "image":
                w, h = png_size(v.image.encoded_image_string)
                if (w, h) != (v.image.width, v.image.height):
                    fail(f"{v.tag} at {e.step}: {v.image.width}x{v.image.height}, PNG {w}x{h}")
                images.setdefault(v.tag, []).append(e.step)

    with open(os.path.join(args.run, "metrics.csv")) as f:
        rows = list(csv.DictReader(f))
    steps = [int(float(r["env_steps"])) for r in rows]
    if sorted(scalars) != steps:
        fail(f"scalar steps {sorted(scalars)} != metrics.csv's env_steps {steps}")
    compared = 0
    for r, step in zip(rows, steps):
        for column, cell in r.items():
            if column == "env_steps" or cell in ("", "nan") or math.isnan(float(cell)):
                continue
            t = tag(column, algorithm)
            if t not in scalars[step]:
                fail(f"step {step}: no scalar {t} for metrics.csv's {column}")
            want, got = float(cell), scalars[step][t]
            if abs(want - got) > 1e-6 * max(1.0, abs(want)):
                fail(f"step {step}: {t} is {got}, metrics.csv's {column} {want}")
            compared += 1

    if [t for t, _ in texts] != ["config"]:
        fail(f"expected one config text, found {[t for t, _ in texts]}")
    text = "\n".join(line[4:] for line in texts[0][1].splitlines())
    if json.loads(text) != config:
        fail("the config text is not config.json")

    if args.images:
        drawn = {t: s for t, s in images.items() if t.startswith("episode/")}
        if len(drawn) != 1 or len(next(iter(drawn.values()))) != args.images:
            fail(f"expected {args.images} episode pictures, found {drawn}")
        if args.attention and len([t for t in images if t.startswith("attention/")]) != 1:
            fail(f"no attention map among {list(images)}")
        for t, s in images.items():
            if len(s) != len(set(s)):
                fail(f"{t}: a step drawn twice: {s}")
    print(f"check_run.py: {len(events)} records, every CRC good; {len(scalars)} scalar events, "
          f"{compared} values equal metrics.csv; images {dict((t, len(s)) for t, s in images.items())}")


if __name__ == "__main__":
    main()
