"""The annotated MCAP file ``<stem>.yawq.mcap``: the verdict of every sample as a
message on ``/yawq/verdict`` and the summary once on ``/yawq/summary``, stamped on
the log's own clock, for Foxglove and PlotJuggler; for an MCAP input, optionally
with the input's own schemas, channels, messages, metadata and attachments copied
beside them.

The verdict messages are ROS 2 CDR (``message_encoding = "cdr"``) with a
``ros2msg`` schema, ``yawq/msg/Verdict`` (:func:`message_definition`): fixed-size
fields (float32 values, NaN where undefined, integers, booleans) and the state's
label, as Foxglove, PlotJuggler and ``mcap_ros2`` decode them. The summary message
is the summary JSON (``message_encoding = "json"``) with a ``jsonschema`` schema in
the form Foxglove's JSON-schema parser accepts (:func:`foxglove_form`), which it
validates against.

The file is assembled here from :mod:`mcap`'s records and opcodes rather than
through ``mcap.writer.Writer``, whose ``add_message`` is a Python call per
message: the 31-byte message record headers and the fixed part of the CDR
messages of a block of samples are one numpy structured array, joined by Arrow to
the state labels into the records of a few chunks (no Python loop over samples).
Chunks are zstd-compressed and indexed (chunk and message indexes, statistics,
summary offsets, the data and summary sections' CRCs), like the library writer's;
a chunk's integrity is zstd's content checksum (``chunks._ZSTD_PARAMS``). The file
is the same, byte for byte, for the same input. Copied input chunks are copied
byte for byte, compressed as they are, with their message indexes; only the file
offsets in their chunk indexes change.

The parts: :mod:`~yawq.outputs.mcap_out.schema` (topic names, the verdict fields,
the summary's Foxglove form), :mod:`~yawq.outputs.mcap_out.cdr` (the verdict
messages' layout, definition and bytes), :mod:`~yawq.outputs.mcap_out.chunks`
(message records and chunks), :mod:`~yawq.outputs.mcap_out.assembler` (the file
record by record), :mod:`~yawq.outputs.mcap_out.copy_input` (reading and copying
an input MCAP) and :mod:`~yawq.outputs.mcap_out.writer` (the entry points).
"""

from .assembler import MAGIC
from .cdr import Bodies, Layout, message_definition, verdict_bodies, verdict_layout
from .chunks import BuiltChunk, build_chunk, build_chunks
from .copy_input import McapInput, free_ids, open_input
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
    "Bodies",
    "BuiltChunk",
    "Layout",
    "McapInput",
    "VerdictField",
    "build_chunk",
    "build_chunks",
    "foxglove_form",
    "free_ids",
    "mcap_writer",
    "message_definition",
    "open_input",
    "result_mcap_writer",
    "schema_of",
    "verdict_bodies",
    "verdict_fields",
    "verdict_layout",
    "write_annotated_mcap",
]
