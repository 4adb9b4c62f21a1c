"""A dance prepared (:func:`.pipeline.prepare_dance`) and played through the backends
(:func:`.benchmark.run_benchmark`), what it was made from (:mod:`.provenance`), and the
similarity-regression baselines (:mod:`.baseline`)."""
