openapi: 3.1.0
info:
  title: grainflow
  version: 0.1.0
paths: {}
