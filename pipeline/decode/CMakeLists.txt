# pipeline/decode: filled in by its module work.
