#!/usr/bin/env python3
"""External reader of hexskin MCAP recordings (docs/RECORDING.md), with the PyPI packages `mcap`,
`jsonschema` and `protobuf` only (see tests/requirements.txt).

    python3 tests/python/read_mcap.py FILE.mcap

Opens the recording, validates every message of every channel against the channel's schema
(message encoding `json` with a `jsonschema` schema; or `protobuf` with a `protobuf` schema, a
FileDescriptorSet: the message must decode and encode back to the same bytes, so nothing in it is
unknown or malformed), and prints one JSON object on stdout:

    {"file": ..., "profile": ..., "library": ..., "messages": N, "start_time": ns, "end_time": ns,
     "channels": [{"id", "topic", "schema", "schema_encoding", "message_encoding", "messages"}],
     "errors": [up to 20 messages], "error_count": N}

Exit status: 0 when every message is valid JSON that its schema accepts, 1 when any is not (or
the file cannot be read), 2 for bad usage, 3 when a Python package is missing.
"""

import argparse
import json
import sys

try:
    import jsonschema
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from mcap.reader import make_reader
except ImportError as e:  # pragma: no cover - depends on the environment
    print(
        f"read_mcap.py: missing Python package {e.name!r}: "
        "pip install -r tests/requirements.txt",
        file=sys.stderr,
    )
    sys.exit(3)

MAX_ERRORS = 20


def protobuf_class(schema):
    """The message class a `protobuf` schema (a FileDescriptorSet) names."""
    files = descriptor_pb2.FileDescriptorSet.FromString(schema.data).file
    pool = descriptor_pool.DescriptorPool()
    pending = list(files)
    while pending:  # add each file after the files it imports
        added = [f for f in pending if all(_has(pool, d) for d in f.dependency)]
        if not added:
            raise ValueError("unresolvable imports: " + ", ".join(f.name for f in pending))
        for f in added:
            pool.Add(f)
            pending.remove(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def _has(pool, name):
    try:
        pool.FindFileByName(name)
        return True
    except KeyError:
        return False


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", help="an .mcap recording")
    args = ap.parse_args()

    errors = []
    error_count = 0

    def fail(msg):
        nonlocal error_count
        error_count += 1
        if len(errors) < MAX_ERRORS:
            errors.append(msg)

    report = {"file": args.file}
    try:
        with open(args.file, "rb") as f:
            reader = make_reader(f)
            header = reader.get_header()
            report["profile"] = header.profile
            report["library"] = header.library
            summary = reader.get_summary()
            if summary is None:
                fail("no summary section (file not finished?)")
                channels, schemas = {}, {}
            else:
                channels, schemas = summary.channels, summary.schemas

            validators = {}
            protobufs = {}
            for sid, schema in sorted(schemas.items()):
                if schema.encoding == "protobuf":
                    try:
                        protobufs[sid] = protobuf_class(schema)
                    except Exception as e:  # noqa: BLE001 - any failure is a report line
                        fail(f"schema {schema.name}: not a usable protobuf schema: {e}")
                    continue
                if schema.encoding != "jsonschema":
                    fail(f"schema {schema.name}: encoding {schema.encoding!r}")
                    continue
                try:
                    doc = json.loads(schema.data)
                    cls = jsonschema.validators.validator_for(doc)
                    cls.check_schema(doc)
                    validators[sid] = cls(doc)
                except Exception as e:  # noqa: BLE001 - any failure is a report line
                    fail(f"schema {schema.name}: not a valid JSON schema: {e}")

            counts = {cid: 0 for cid in channels}
            total = 0
            start = end = None
            for schema, channel, message in reader.iter_messages():
                total += 1
                counts[channel.id] = counts.get(channel.id, 0) + 1
                start = message.log_time if start is None else min(start, message.log_time)
                end = message.log_time if end is None else max(end, message.log_time)
                where = f"{channel.topic} #{message.sequence} @ {message.log_time}"
                if channel.message_encoding == "protobuf":
                    cls = protobufs.get(schema.id) if schema is not None else None
                    if cls is None:
                        fail(f"{where}: no usable protobuf schema")
                        continue
                    try:
                        decoded = cls.FromString(message.data)
                    except Exception as e:  # noqa: BLE001 - any failure is a report line
                        fail(f"{where}: not a {schema.name}: {e}")
                        continue
                    if decoded.SerializeToString() != message.data:
                        fail(f"{where}: does not encode back to its bytes")
                    continue
                if channel.message_encoding != "json":
                    fail(f"{where}: message encoding {channel.message_encoding!r}")
                    continue
                try:
                    value = json.loads(message.data)
                except ValueError as e:
                    fail(f"{where}: not JSON: {e}")
                    continue
                v = validators.get(schema.id) if schema is not None else None
                if v is None:
                    fail(f"{where}: no usable schema")
                    continue
                for err in v.iter_errors(value):
                    path = "/".join(str(p) for p in err.absolute_path)
                    fail(f"{where}: {path or '(root)'}: {err.message}")
    except Exception as e:  # noqa: BLE001 - a broken file is a failure, reported on one line
        fail(f"cannot read {args.file}: {type(e).__name__}: {e}")
        channels, schemas, counts, total, start, end = {}, {}, {}, 0, None, None

    report["messages"] = total
    report["start_time"] = start
    report["end_time"] = end
    report["channels"] = [
        {
            "id": cid,
            "topic": ch.topic,
            "schema": schemas[ch.schema_id].name if ch.schema_id in schemas else None,
            "schema_encoding": schemas[ch.schema_id].encoding if ch.schema_id in schemas else None,
            "message_encoding": ch.message_encoding,
            "messages": counts.get(cid, 0),
        }
        for cid, ch in sorted(channels.items())
    ]
    report["errors"] = errors
    report["error_count"] = error_count
    print(json.dumps(report))
    for e in errors:
        print(f"read_mcap.py: {e}", file=sys.stderr)
    return 1 if error_count else 0


if __name__ == "__main__":
    sys.exit(main())
