"""``anc report``: a folder of artefacts -> report.md, index.html and PNG figures (SPEC §8)."""
