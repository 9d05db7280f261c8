"""Full studies: each module NAME here is `python -m gmrl_lite study NAME`.

A study runs many training runs (resumable: finished runs are kept and
skipped) and writes compact results under `data/<study>/` with a
`PROVENANCE.json` naming the command, package version, git commit and date.
"""
