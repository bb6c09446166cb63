"""Fleet pipelines: many recordings into one Parquet dataset, trends and degradation."""
