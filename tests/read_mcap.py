#!/usr/bin/env python3
"""An independent reader of laservs' trajectories.mcap: the Python `mcap` package iterates the
messages, and every JSON payload is validated against its channel's JSON Schema with
`jsonschema`. Prints a JSON summary (topics, message counts, attachments, metadata) for the
Rust test to compare with what it wrote.

    python3 tests/read_mcap.py reports/paper/trajectories.mcap
"""

import json
import sys

import jsonschema
from mcap.reader import make_reader


def main(path):
    counts = {}
    validators = {}
    last = {}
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
            payload = json.loads(message.data)
            validator.validate(payload)
            if message.log_time != round(payload["t"] * 1e9):
                raise SystemExit(f"{channel.topic}: log_time {message.log_time} is not t = {payload['t']}")
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            last[channel.topic] = payload["state"]
        f.seek(0)
        reader = make_reader(f)
        attachments = sorted(a.name for a in reader.iter_attachments())
        f.seek(0)
        metadata = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    json.dump(
        {
            "messages": counts,
            "final_state": last,
            "schemas": len(validators),
            "attachments": attachments,
            "metadata": metadata,
        },
        sys.stdout,
        sort_keys=True,
    )


if __name__ == "__main__":
    main(sys.argv[1])
