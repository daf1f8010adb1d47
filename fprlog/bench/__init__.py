"""The source study's benchmark: its test sets as problems (:mod:`fprlog.bench.scenarios`)."""
