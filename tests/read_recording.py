#!/usr/bin/env python3
"""Reads a cell recording with the Python `mcap` package, an independent reader, and checks
it the way a viewer such as Foxglove would use it:

- every channel has a JSON Schema, and every message validates against it (`jsonschema`);
- enumerations are names, not codes; no padding field is recorded;
- log_time is plant time: a sensor sample's and a ground-truth sample's log_time is their
  own time_ns, and a cycle event's is its plant_time_ns;
- the chunks are compressed, and a `cell` metadata record holds the cycle and the
  configuration.

Prints one JSON object of what it counted; exits 1 naming the first problem.

Usage: read_recording.py RECORDING.mcap
"""

import json
import sys
from collections import Counter

import jsonschema
from mcap.reader import make_reader


def fail(text):
    print(f"read_recording: {text}", file=sys.stderr)
    sys.exit(1)


def main(path):
    validators = {}
    counts = Counter()
    log_times, publish_times = [], []
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            fail("no summary section (the recording was not finished)")
        compressions = sorted({c.compression for c in summary.chunk_indexes})
        if not compressions or "" in compressions:
            fail(f"uncompressed chunks (compressions: {compressions})")
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        if "cell" not in metadata:
            fail(f"no `cell` metadata record (records: {sorted(metadata)})")
        cell = metadata["cell"]
        config = json.loads(cell["configuration"])
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is None or schema.encoding != "jsonschema":
                fail(f"channel {channel.topic} has no JSON Schema")
            if channel.id not in validators:
                compiled = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(compiled)
                if compiled.get("properties") in (None, {}):
                    fail(f"{schema.name}: the schema names no field")
                validators[channel.id] = jsonschema.Draft202012Validator(compiled)
            body = json.loads(message.data)
            errors = sorted(validators[channel.id].iter_errors(body), key=str)
            if errors:
                fail(f"{channel.topic} message {message.sequence} does not match {schema.name}: {errors[0].message}")
            if any(k.startswith("_reserved") for k in body):
                fail(f"{channel.topic}: padding recorded")
            if "time_ns" in body and schema.name.split(".")[1] in ("SensorSample", "GroundTruth"):
                if message.log_time != body["time_ns"]:
                    fail(f"{channel.topic}: log_time {message.log_time} is not the plant time {body['time_ns']}")
            if schema.name.split(".")[1] == "CycleEvent" and message.log_time != body["plant_time_ns"]:
                fail(f"{channel.topic}: log_time is not the event's plant time")
            counts[channel.topic] += 1
            log_times.append(message.log_time)
            publish_times.append(message.publish_time)
    if not counts:
        fail("no messages")
    print(
        json.dumps(
            {
                "messages": sum(counts.values()),
                "channels": dict(counts),
                "compressions": compressions,
                "chunk_bytes": sum(c.compressed_size for c in summary.chunk_indexes),
                "chunk_bytes_uncompressed": sum(c.uncompressed_size for c in summary.chunk_indexes),
                "log_time_span_s": (max(log_times) - min(log_times)) / 1e9,
                "publish_time_span_s": (max(publish_times) - min(publish_times)) / 1e9,
                "metadata": {"cycle_id": cell.get("cycle_id"), "clock": cell.get("clock"), "ran_on": cell.get("ran_on")},
                "config_clock": config["cell"]["clock"],
            }
        )
    )


if __name__ == "__main__":
    if len(sys.argv) != 2:
        fail("usage: read_recording.py RECORDING.mcap")
    main(sys.argv[1])
