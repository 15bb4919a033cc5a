# deploy: see the issue that builds it.
