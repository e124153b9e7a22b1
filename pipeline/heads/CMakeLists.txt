# pipeline/heads: filled in by its module work.
