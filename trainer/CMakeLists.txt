# trainer: see the issue that builds it.
