"""Evaluation: Table I with floors and recovery, the paper's figures, videos and the report."""
