"""Runtime tools: the pipeline benchmark (bench_pipeline)."""
