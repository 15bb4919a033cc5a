# envs: see the issue that builds it.
