"""The annotated MCAP file ``<stem>.yawq.mcap``: the verdict of every sample as a
JSON message on ``/yawq/verdict`` and the summary once on ``/yawq/summary``,
stamped on the log's own clock, for Foxglove and PlotJuggler; for an MCAP input,
optionally with the input's own schemas, channels, messages, metadata and
attachments copied beside them.

Messages are JSON (``message_encoding = "json"``) with a ``jsonschema`` schema
that Foxglove's JSON-schema parser accepts (one type per property, objects
with properties, arrays with typed items; it rejects ``"null"`` and type
lists), and every message validates against its channel's schema: a value that
is undefined (NaN, infinity, null) is left out of the message, its key not
``required``. The summary message is the summary JSON in that form
(:func:`foxglove_form`).

The file is assembled here from :mod:`mcap`'s records and opcodes rather than
through ``mcap.writer.Writer``, whose ``add_message`` is a Python call per
message: the JSON text of a block of samples is formatted column by column
(numbers by orjson, one call per column, in their shortest round-trip form, the
measured quantities as float32 (``schema.SINGLE_NOTE``); fields of few values as
words taken by code),
the 31-byte message record headers are one numpy structured array, and the two
are joined by Arrow into the records of a few chunks (no Python loop over
samples). Chunks are zstd-compressed and indexed (chunk and message indexes,
statistics, summary offsets, the data and summary sections' CRCs), like the
library writer's; a chunk's integrity is zstd's content checksum
(``chunks._ZSTD_PARAMS``). The file is the
same, byte for byte, for the same input.
Copied input chunks are copied byte for byte, compressed as they are, with
their message indexes; only the file offsets in their chunk indexes change.

The parts: :mod:`~yawq.outputs.mcap_out.schema` (topic names, the verdict fields,
the JSON schemas, the summary's Foxglove form), :mod:`~yawq.outputs.mcap_out.encode`
(the JSON text of whole columns), :mod:`~yawq.outputs.mcap_out.chunks` (message
records and chunks), :mod:`~yawq.outputs.mcap_out.assembler` (the file record by
record), :mod:`~yawq.outputs.mcap_out.copy_input` (reading and copying an input
MCAP) and :mod:`~yawq.outputs.mcap_out.writer` (the entry points).
"""

from .assembler import MAGIC
from .chunks import BuiltChunk, build_chunk, build_chunks
from .copy_input import McapInput, free_ids, open_input
from .encode import json_values, verdict_payloads
from .schema import (
    SUMMARY_SCHEMA_NAME,
    SUMMARY_TOPIC,
    VERDICT_FIELDS,
    VERDICT_SCHEMA_NAME,
    VERDICT_TOPIC,
    VerdictField,
    foxglove_form,
    schema_of,
    verdict_fields,
    verdict_schema,
)
from .writer import METADATA_NAME, mcap_writer, result_mcap_writer, write_annotated_mcap

__all__ = [
    "MAGIC",
    "METADATA_NAME",
    "SUMMARY_SCHEMA_NAME",
    "SUMMARY_TOPIC",
    "VERDICT_FIELDS",
    "VERDICT_SCHEMA_NAME",
    "VERDICT_TOPIC",
    "BuiltChunk",
    "McapInput",
    "VerdictField",
    "build_chunk",
    "build_chunks",
    "foxglove_form",
    "free_ids",
    "json_values",
    "mcap_writer",
    "open_input",
    "result_mcap_writer",
    "schema_of",
    "verdict_fields",
    "verdict_payloads",
    "verdict_schema",
    "write_annotated_mcap",
]
