"""``dancebench sweep``: many cases (clips x seeds x variabilities, each through the same
backends and modes), in parallel, resumable, summarised.

- :mod:`.definition`: the sweep, its cases, their folders and identities;
- :mod:`.config`: a definition from the command line and/or a TOML file;
- :mod:`.case`: one case in its worker, and the state of a case folder on resume;
- :mod:`.local`, :mod:`.ray_`: the executors (local processes; Ray tasks), one interface;
- :mod:`.run`: :func:`~dancebench.sweep.run.run_sweep`, the driver;
- :mod:`.summary`, :mod:`.summary_html`: summary.csv / .md / .html across the cases.

Layout of a sweep folder::

    sweep.json                     the definition and every case's folder, key and identity
    summary.csv  summary.md  summary.html
    <clip stem>/seed<N>-var<V>/    one case: a `dancebench run` results folder
                                   (metrics.json last = finished), or error.json if it failed
"""
