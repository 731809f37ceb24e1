"""The application layer: what the ``yawq`` commands do between parsing the command
line (:mod:`yawq.cli`) and the analysis core (:mod:`yawq.pipeline` and below).

* :mod:`~yawq.app.settings`: what the user asked for (:class:`RunConfig`), merged
  with the vehicle file, the channel map and the criteria files (:func:`prepare`);
* :mod:`~yawq.app.inputs`: paths, globs and folders to the logs; output names;
  standard input;
* :mod:`~yawq.app.run`: one log read, analysed, judged and written (:func:`process`
  returns a :class:`LogReport` whatever happens);
* :mod:`~yawq.app.parallel`: many logs in local processes or on a Dask cluster
  (:class:`Runner`: the ``--jobs`` check, the workers' signals, the allocator tuning);
* :mod:`~yawq.app.analyse`, :mod:`~yawq.app.compare`, :mod:`~yawq.app.simulate`: each
  command's work before printing.

The CLI prints what these return; the core knows nothing of them.
"""
