"""Everything yawq writes, apart from the readers and the analysis.

- :mod:`.atomic` — staging files as hidden temporaries and renaming them into
  place all or none; never over an input;
- :mod:`.annotated` — the annotated Parquet table and its metadata;
- :mod:`.files` — one log's output set (Parquet, summary JSON and Markdown,
  extras), the JSON text;
- :mod:`.logs` — canonical logs for ``yawq simulate`` and ``yawq samples``;
- :mod:`.figures` — the paper's panels as PNG; :mod:`.html` — the HTML page;
- :mod:`.junit` — the JUnit XML report of a CI gate.
"""
