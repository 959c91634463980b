#!/usr/bin/env python3
"""An independent reader of laservs' trajectories.mcap: the Python `mcap` package iterates the
messages, and every JSON payload is validated against its channel's JSON Schema with
`jsonschema` (laservs.Step and Foxglove's own schemas alike). Each message's log time must be
its payload's time; every blank image must be a valid PNG (chunk CRCs, zlib stream) of its
camera's calibrated size. Prints a JSON summary (topics, message counts, schemas, attachments,
metadata) for the Rust test to compare with what it wrote.

    python3 tests/read_mcap.py reports/paper/trajectories.mcap
"""

import base64
import json
import struct
import sys
import zlib

import jsonschema
from mcap.reader import make_reader


def ns(ts):
    return ts["sec"] * 1_000_000_000 + ts["nsec"]


def png_size(data, topic):
    """Width and height of a PNG whose every chunk CRC and zlib stream check; its pixels must
    all be 0."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise SystemExit(f"{topic}: not a PNG")
    at, idat, size = 8, b"", None
    while at < len(data):
        (length,) = struct.unpack(">I", data[at : at + 4])
        kind = data[at + 4 : at + 8]
        body = data[at + 8 : at + 8 + length]
        (crc,) = struct.unpack(">I", data[at + 8 + length : at + 12 + length])
        if zlib.crc32(kind + body) != crc:
            raise SystemExit(f"{topic}: bad CRC in {kind!r}")
        if kind == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", body[:10])
            size = (w, h, depth, colour)
        elif kind == b"IDAT":
            idat += body
        at += 12 + length
    w, h, depth, colour = size
    raw = zlib.decompress(idat)
    row = 1 + (w * depth + 7) // 8
    if len(raw) != row * h or any(raw):
        raise SystemExit(f"{topic}: the image data is not {h} blank rows of {row} bytes")
    return w, h


def main(path):
    steps, foxglove, validators, names, last = {}, {}, {}, set(), {}
    calibrations, images = {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is None or schema.encoding != "jsonschema":
                raise SystemExit(f"{channel.topic}: no jsonschema schema")
            if channel.message_encoding != "json":
                raise SystemExit(f"{channel.topic}: message encoding {channel.message_encoding}")
            validator = validators.get(schema.id)
            if validator is None:
                document = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(document)
                validator = validators[schema.id] = jsonschema.Draft202012Validator(document)
                names.add(schema.name)
            payload = json.loads(message.data)
            validator.validate(payload)
            if schema.name == "laservs.Step":
                when = round(payload["t"] * 1e9)
                steps[channel.topic] = steps.get(channel.topic, 0) + 1
                last[channel.topic] = payload["state"]
            else:
                foxglove[channel.topic] = foxglove.get(channel.topic, 0) + 1
                if schema.name == "foxglove.ImageAnnotations":
                    stamps = {ns(a["timestamp"]) for a in payload["points"] + payload["circles"]}
                    if len(stamps) > 1:
                        raise SystemExit(f"{channel.topic}: annotations of several times")
                    when = stamps.pop() if stamps else message.log_time
                else:
                    when = ns(payload["timestamp"])
                camera = channel.topic.rsplit("/", 1)[0]
                if schema.name == "foxglove.CameraCalibration":
                    calibrations[camera] = (payload["width"], payload["height"])
                if schema.name == "foxglove.CompressedImage":
                    if payload["format"] != "png":
                        raise SystemExit(f"{channel.topic}: format {payload['format']}")
                    images[camera] = png_size(base64.b64decode(payload["data"]), channel.topic)
            if message.log_time != when:
                raise SystemExit(f"{channel.topic}: log_time {message.log_time} is not {when}")
        f.seek(0)
        reader = make_reader(f)
        attachments = sorted(a.name for a in reader.iter_attachments())
        f.seek(0)
        metadata = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    if images != calibrations:
        raise SystemExit(f"image sizes {images} are not the calibrations' {calibrations}")
    json.dump(
        {
            "messages": steps,
            "foxglove": foxglove,
            "final_state": last,
            "schemas": sorted(names),
            "images": len(images),
            "attachments": attachments,
            "metadata": metadata,
        },
        sys.stdout,
        sort_keys=True,
    )


if __name__ == "__main__":
    main(sys.argv[1])
