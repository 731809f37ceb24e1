"""Bulk decoding of fixed-layout ROS messages with numpy, straight from the raw bytes.

Decoding a ROS message into a Python object costs 5-20 µs, so the library
decoders (``mcap_ros2``/``mcap_ros1`` for MCAP, rosbags for bags) read
50-180k messages per second. The decoders here never build a message object:

1. **Raw bytes, no per-message Python.** The payloads of the requested topics
   are gathered into one buffer plus numpy arrays of start offsets, lengths and
   clocks (:class:`~yawq.io.bulk.core.Rows`): for MCAP from the summary's chunk
   indexes and the per-chunk ``MessageIndex`` records
   (:func:`~yawq.io.bulk.mcap_index.mcap_batches`); for ROS 1 bags from the
   chunk-info and ``IndexData`` records (:class:`~yawq.io.bulk.ros1_index.Ros1Bag`);
   for ROS 2 ``.db3`` storage from one SQL query whose aggregates concatenate
   the rows inside SQLite (:func:`~yawq.io.bulk.ros2_db3.db3_batch`). Each chunk
   is decompressed once.
2. **Offsets from the message definition.** :func:`~yawq.io.bulk.cdr_layout.make_plan`
   flattens the message type (rosbags field definitions) into primitives, fixed
   arrays, strings and sequences of primitives, and
   :meth:`~yawq.io.bulk.cdr_layout.Plan.run` walks that list with *per-message*
   offset arrays: a string (e.g. ``header.frame_id``) or a sequence moves the
   following fields by its own length in each message, CDR alignment is applied
   to the real position, and as long as every message has the same string
   lengths the walk stays scalar. Values are then read with one fancy-indexing
   gather per field from a strided, unaligned view of the buffer.

Anything the bulk path cannot do exactly like the library is reported by
raising :class:`~yawq.io.bulk.core.BulkUnavailableError`; the readers then use
the library path for that topic (or file), so results and error messages are
unchanged. That covers variable-length arrays of strings or messages,
``wstring``, big-endian CDR, messages whose size does not match their layout,
MCAP files without index or summary (truncated files), chunk compressions other
than none/lz4/zstd (bz2 for ROS 1), per-message compressed ROS 2 bags, and
topics whose channels mix schemas.

Which path is used: ``read_mcap``/``read_bag`` take ``decoder="auto"`` (bulk
where possible, the default), ``"bulk"`` (raise ``BulkUnavailableError``
instead of falling back; for tests and benchmarks) or ``"library"``. When the
argument is None, the environment variable ``YAWQ_DECODER`` and then
:data:`yawq.io.bulk.core.DEFAULT_DECODER` decide. The logger ``yawq.io.bulk``
notes each fallback at DEBUG level.

Modules, one job each:

* :mod:`~yawq.io.bulk.core`: decoder choice and fallbacks, the batch data model
  (:class:`~yawq.io.bulk.core.Rows`, :class:`~yawq.io.bulk.core.Decoded`),
  unaligned byte views, and assembling :class:`~yawq.io.raw.RawSeries`;
* :mod:`~yawq.io.bulk.cdr_layout`: CDR / ROS 1 fixed-layout planning and the
  numpy decoding of batches;
* :mod:`~yawq.io.bulk.mcap_index`: MCAP chunk and message index parsing;
* :mod:`~yawq.io.bulk.ros1_index`: the ROS 1 bag index (connections, chunk
  infos, ``IndexData``) and the bag's typestore;
* :mod:`~yawq.io.bulk.ros2_db3`: the rows of ROS 2 ``.db3`` storage in one query.
"""
