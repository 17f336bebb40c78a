openapi: 3.1.0
info:
  title: grainflow
  version: 0.1.0
  summary: Simulations of vibrated granular beds (2D DEM) as jobs over HTTP.
  description: |
    grainflow runs discrete-element simulations of a vibrated bed of disks
    (docs/model.md) as jobs: submit the run parameters, poll the job until it has
    succeeded, then read its result, its flow field and its snapshots.

    ```sh
    curl --json '{"periods_transient": 2, "periods_measure": 4, "snapshot_every": 2}' http://127.0.0.1:8080/v1/jobs
    curl http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12
    curl http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/result
    ```

    Send bodies as JSON (`curl --json`, or `-H 'Content-Type: application/json'`):
    `curl -d` sends form-urlencoded, which is refused with 415.

    **Errors.** Every error is an RFC 9457 problem (`application/problem+json`,
    schema `Problem`) whose `type` is `https://grainflow.dev/problems/<slug of the title>`
    and whose `instance` is the request path; validation problems list every
    offending field in `errors`. Besides the statuses listed per operation, the
    HTTP layer may answer any request with 400 (a malformed request line or
    header), 408, 414 or 431, also as problems.

    **Authentication.** A server started with `--token-file` (or `GRAINFLOW_TOKEN`)
    requires `Authorization: Bearer <token>` (the scheme in any case, RFC 9110) on
    every route but `/healthz` and the web page's files (`/`, `/app.js`,
    `/style.css` and the modules `/{module}.js`, `/views/{view}.js`), which hold no
    data and which a browser loads before it can send a token (`curl -H "Authorization: Bearer $TOKEN" ...`); without a token every
    route is open.

    **Limits.** Bodies are at most 64 KiB by default (413) and must carry a
    Content-Length: a chunked body is 411. One job may have at most 100000
    particles, 100000 periods (`periods_transient + periods_measure`),
    2e8 particle-periods, 1000 snapshots and 2e7 snapshot values (5 per particle
    each); at most 1000 jobs wait in the queue (503 with Retry-After beyond).
    All are settings of `grainflow serve`; a job beyond one is a 400
    "Limit exceeded" naming the parameter to change.

    **Files.** Besides JSON, a job's results come in the formats DEM tools
    open directly: snapshots as LAMMPS text dumps (`.dump`, and all of them
    as `trajectory.dump`), legacy VTK (`.vtk`) and CSV (`.csv`); the flow
    field as CSV and VTK; a sweep as `table.csv`; the job list as
    `/v1/jobs.csv`. `Accept: text/csv` on `/flow` and `/snapshots/{n}` gives
    the CSV. Every double is printed with `%.17g` and reads back to itself.

    **Compression.** A response is compressed when the request's
    `Accept-Encoding` offers brotli (`br`, preferred) or `gzip`, and sent
    as it is otherwise (`curl --compressed`, Python's urllib and pandas
    with gzip).
servers:
  - url: http://127.0.0.1:8080
    description: "`grainflow serve` with its defaults"
security:
  - {}
  - bearerAuth: []
tags:
  - name: jobs
    description: Simulation runs and their data.
  - name: sweeps
    description: Many jobs over a range of Gamma, seeds and contact parameters, and the onset of convection.
  - name: onsets
    description: Adaptive onset studies that place their runs until Gamma_c is known to a tolerance.
  - name: web
    description: The web page.
  - name: service
    description: Health, metrics and this document.

paths:
  /healthz:
    get:
      tags: [service]
      operationId: getHealth
      summary: Liveness and database check
      description: |
        200 when the server answers and its database can be read. Needs no token.

        `curl http://127.0.0.1:8080/healthz`
      security: []
      responses:
        "200":
          description: The service is up.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /metrics:
    get:
      tags: [service]
      operationId: getMetrics
      summary: Prometheus metrics
      description: |
        Prometheus text exposition format 0.0.4 (`Content-Type: text/plain; version=0.0.4`):
        `grainflow_jobs{state}`, `grainflow_queue_depth`, `grainflow_workers`,
        `grainflow_workers_busy`, `grainflow_particle_steps_total`,
        `grainflow_job_runs_total{outcome}`,
        `grainflow_http_requests_total{method,route,status}` and the histogram
        `grainflow_http_request_duration_seconds{route}`, where `route` is the
        path template of this document (`/v1/jobs/{id}`), or `unmatched`.

        `curl http://127.0.0.1:8080/metrics`
      responses:
        "200":
          description: The metrics.
          content:
            text/plain:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /openapi.yaml:
    get:
      tags: [service]
      operationId: getOpenApi
      summary: This document
      description: |
        The OpenAPI document of the running server, compiled into it.

        `curl http://127.0.0.1:8080/openapi.yaml`
      responses:
        "200":
          description: The OpenAPI 3.1 document.
          content:
            application/yaml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}

  /v1/jobs:
    post:
      tags: [jobs]
      operationId: createJob
      summary: Submit a run
      description: |
        Queues a run with the given parameters; absent ones take their
        defaults. The job returned carries the parameters as they will be used,
        the derived defaults filled in. Poll `GET /v1/jobs/{id}` until its
        `state` is `succeeded`, `failed` or `cancelled`.

        ```sh
        curl --json '{"periods_transient": 2, "periods_measure": 4, "snapshot_every": 2}' http://127.0.0.1:8080/v1/jobs
        curl --json '{"particles": 400, "width": 40, "gamma": 2}' -H 'Idempotency-Key: study-7-run-1' http://127.0.0.1:8080/v1/jobs
        curl --json @params.json http://127.0.0.1:8080/v1/jobs
        ```

        With an `Idempotency-Key`, a repeated request with the same parameters
        (as used, so equal values written differently count as the same) returns
        the job it created before with 200; the same key with other parameters is 422.
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        required: false
        description: The run parameters. An empty body runs every default.
        content:
          application/json:
            schema: {$ref: "#/components/schemas/JobParams"}
            example: {periods_transient: 2, periods_measure: 4, snapshot_every: 2}
      responses:
        "201":
          description: The job was queued.
          headers:
            Location:
              description: The job's path, `/v1/jobs/{id}`.
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "200":
          description: |
            The Idempotency-Key was used before with the same parameters: the job
            it created, in its present state.
          headers:
            Location:
              description: The job's path, `/v1/jobs/{id}`.
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "400":
          description: |
            The body is not JSON or not an object ("Bad request"); a parameter is
            unknown, of the wrong type or out of range, or parameters conflict
            ("Validation failed", every offending field in `errors`); the run is
            beyond one of this server's limits ("Limit exceeded", naming the
            parameter to change); or the Idempotency-Key is not 1 to 255 visible
            ASCII characters.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
              example:
                type: https://grainflow.dev/problems/validation-failed
                title: Validation failed
                status: 400
                detail: "the run parameters are invalid: gamma must be in (0, 1000], got -1; colour unknown parameter"
                instance: /v1/jobs
                errors:
                  - {field: gamma, message: "must be in (0, 1000], got -1"}
                  - {field: colour, message: unknown parameter}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/IdempotencyKeyReused"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}
    get:
      tags: [jobs]
      operationId: listJobs
      summary: List jobs, newest first
      description: |
        Pages through the jobs newest first. Pass the `next_page_token` of a page
        as `page_token` to get the next one; it is null on the last page.

        ```sh
        curl 'http://127.0.0.1:8080/v1/jobs?state=succeeded&limit=50'
        curl 'http://127.0.0.1:8080/v1/jobs?limit=50&page_token=v2a'
        ```
      parameters:
        - name: state
          in: query
          description: Only jobs in this state.
          schema: {$ref: "#/components/schemas/JobState"}
        - name: limit
          in: query
          description: Jobs on one page.
          schema: {type: integer, minimum: 1, maximum: 100, default: 20}
        - name: page_token
          in: query
          description: The `next_page_token` of the page before; opaque.
          schema: {type: string}
      responses:
        "200":
          description: One page of jobs.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/JobList"}
        "400":
          description: |
            `state`, `limit` or `page_token` is not a valid value ("Validation
            failed", the parameter named in `errors`).
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs.csv:
    get:
      tags: [jobs]
      operationId: listJobsCsv
      summary: Every job (or every job in one state) as a CSV table
      description: |
        A row per job, newest first, no index column: `id,state,created_at,
        finished_at,sweep_id,onset_id`, then every run parameter any listed job has
        (as used, defaults filled in), then `J,R,Ybar,surface_height,psi6_settled,psi6_mean`,
        empty until the job has succeeded. Not paged. Numbers printed with `%.17g`.

        `curl -o jobs.csv 'http://127.0.0.1:8080/v1/jobs.csv?state=succeeded'`
      parameters:
        - name: state
          in: query
          required: false
          description: Only jobs in this state.
          schema: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
      responses:
        "200":
          description: The table.
          headers:
            Content-Disposition: {$ref: "#/components/headers/ContentDisposition"}
          content:
            text/csv:
              schema: {type: string}
        "400":
          description: "`state` is not a job state."
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJob
      summary: A job, with its state and progress
      description: |
        `curl http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12`
      responses:
        "200":
          description: The job.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}
    delete:
      tags: [jobs]
      operationId: deleteJob
      summary: Delete a finished job with its data
      description: |
        Deletes a succeeded, failed or cancelled job with its result, flow field
        and snapshots. A queued or running job is 409: cancel it first.

        `curl -X DELETE http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12`
      responses:
        "204":
          description: Deleted.
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409":
          description: The job is queued or running.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}:cancel:
    parameters:
      - $ref: "#/components/parameters/JobId"
    post:
      tags: [jobs]
      operationId: cancelJob
      summary: Cancel a queued or running job
      description: |
        A queued job is cancelled at once; a running one stops within about a
        period of the vibration, so the job returned may still be `running` with
        `cancel_requested` true. Cancelling a cancelled job again changes
        nothing (200). The job is kept: delete it to remove it.

        `curl -X POST http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12:cancel`
      responses:
        "200":
          description: The job after the request.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409":
          description: The job has succeeded or failed already.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/result:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJobResult
      summary: The measured result of a succeeded job
      description: |
        `curl http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/result`
      responses:
        "200":
          description: The result.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Result"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/NotFinished"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/flow:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJobFlow
      summary: The time-averaged flow field of a succeeded job
      description: |
        The mean particle flux J(X, Y) in cells of one diameter, every cell
        listed row by row, and the row flow J(Y). `J` and `Ybar` repeat the result's.

        With `Accept: text/csv` (and application/json not preferred) the
        body is `/flow.csv`'s.

        ```sh
        curl http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/flow
        curl -H 'Accept: text/csv' http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/flow
        ```
      responses:
        "200":
          description: The flow field.
          headers:
            Vary: {$ref: "#/components/headers/VaryAccept"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Flow"}
            text/csv:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/NotFinished"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "500":
          description: The job succeeded but its flow field is missing from the store.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/flow.svg:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJobFlowSvg
      summary: The flow field of a succeeded job as an SVG picture
      description: |
        Arrows of J(X, Y) over the vessel, with the static surface Ybar.

        `curl -o flow.svg http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/flow.svg`
      responses:
        "200":
          description: The picture.
          content:
            image/svg+xml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/NotFinished"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "500":
          description: The job succeeded but its flow field is missing from the store.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/flow.csv:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJobFlowCsv
      summary: The flow field of a succeeded job as CSV
      description: |
        Columns `X,Y,jx,jy`, a row per cell (X fastest), no index column: the
        cell (X, Y) spans x in [X d, (X+1) d) from the left wall and y in
        [Y d, (Y+1) d) above the bottom; J in cells per period. Numbers as in
        the JSON, printed with `%.17g`. A run with error bars (16 or more
        measured periods, docs/statistics.md) adds `jx_stderr,jy_stderr`, the
        per-cell standard errors. Also served by `/flow` with
        `Accept: text/csv`.

        `curl -o flow.csv http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/flow.csv`
      responses:
        "200":
          description: The cells.
          headers:
            Content-Disposition: {$ref: "#/components/headers/ContentDisposition"}
          content:
            text/csv:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/NotFinished"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "500":
          description: The job succeeded but its flow field is missing from the store.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/flow.vtk:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJobFlowVtk
      summary: The flow field of a succeeded job as legacy VTK STRUCTURED_POINTS
      description: |
        ASCII legacy VTK 3.0: DIMENSIONS columns rows 1, ORIGIN at the centre
        of cell (0, 0) (d/2, d/2, 0), SPACING d (the cell size), and POINT_DATA
        `J` (VECTORS, z = 0). ParaView's Glyph filter on `J` draws the arrows
        of the flow field.

        `curl -o flow.vtk http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/flow.vtk`
      responses:
        "200":
          description: The field.
          headers:
            Content-Disposition: {$ref: "#/components/headers/ContentDisposition"}
          content:
            text/plain:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/NotFinished"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "500":
          description: The job succeeded but its flow field is missing from the store.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/trajectory.dump:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJobTrajectoryDump
      summary: Every snapshot of a job as one LAMMPS text dump, frame after frame
      description: |
        The frames of `/snapshots/{n}.dump` for every snapshot there is, in
        index order (`ITEM: TIMESTEP` is the index n), sent as they are read
        (chunked). A running job's trajectory holds the frames taken so far.
        OVITO, VMD, `ase.io.read(f, format="lammps-dump-text", index=":")` and
        LAMMPS's `read_dump` read it.

        `curl -o trajectory.dump http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/trajectory.dump`
      responses:
        "200":
          description: The trajectory.
          headers:
            Content-Disposition: {$ref: "#/components/headers/ContentDisposition"}
          content:
            text/plain:
              schema: {type: string}
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/snapshots:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: listJobSnapshots
      summary: The snapshots a job has taken so far
      description: |
        The settled state (index 0, kind `settled`), then one snapshot every
        `snapshot_every` periods at the sampling phase (kind `sample`). Lists
        what is there, also while the job runs; empty while it is queued.

        `curl http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/snapshots`
      responses:
        "200":
          description: The snapshots, by index.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/SnapshotList"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/snapshots/{n}.svg:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - $ref: "#/components/parameters/SnapshotIndex"
      - name: color
        in: query
        required: false
        description: |
          `none` (the default): plain disks; `psi6`: each disk filled by its
          local |psi_6,i|, pale yellow (0, disordered) to dark blue (1, a
          triangular neighbourhood), with a colour bar (docs/pictures.md).
        schema: {type: string, enum: [none, psi6], default: none}
    get:
      tags: [jobs]
      operationId: getJobSnapshotSvg
      summary: One snapshot as an SVG picture of the disks in the vessel, at their sizes
      description: |
        Each disk is drawn with its own radius. The frames of one job share
        their vertical range, so that they line up.

        `curl -o snapshot-2.svg http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/snapshots/2.svg`
        `curl -o order-2.svg 'http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/snapshots/2.svg?color=psi6'`
      responses:
        "200":
          description: The picture.
          content:
            image/svg+xml:
              schema: {type: string}
        "400":
          description: "`n` is not an integer >= 0 (field `n`), or `color` is neither none nor psi6 (field `color`); \"Validation failed\"."
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404":
          description: No job with this id, or the job has no snapshot n.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/snapshots/{n}.dump:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - $ref: "#/components/parameters/SnapshotIndex"
    get:
      tags: [jobs]
      operationId: getJobSnapshotDump
      summary: One snapshot as a LAMMPS text dump (OVITO, VMD, ASE, read_dump)
      description: |
        The frame as LAMMPS's `dump custom ... id type x y z vx vy vz radius psi6`
        writes it (radius d_i/2 per disk; psi6 its |psi_6,i|, as a compute's per-atom column) (z = vz = 0: ASE reads positions and velocities only as
        three columns): `ITEM: TIMESTEP` (the snapshot index n; its period and time
        are in the snapshot list), `ITEM: NUMBER OF ATOMS`,
        `ITEM: BOX BOUNDS ff ff pp` (x: the walls 0..W, y: the bottom to the
        top of the highest particle, each widened to include every particle's
        edge; z: minus to plus the largest radius, so a 2D LAMMPS deck reads it), then
        `ITEM: ATOMS id type x y z vx vy vz radius psi6` (type 1). LAMMPS's
        read_dump has no radius field: `read_dump ... q label q radius` reads it.
        Positions in the vessel frame: x from the left wall, y - y_b(t) above
        the bottom (at the samples t_n = 3T/4 + nT the bottom is at y_b = 0 up to
        rounding; the settled frame, index 0, has y_b = b). Velocities are the
        lab-frame ones of the JSON snapshot. Particle ids are the index in the
        JSON arrays + 1. Every number is printed with `%.17g` and reads back
        to the same double.

        `curl -o snapshot-2.dump http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/snapshots/2.dump`
      responses:
        "200":
          description: The file.
          headers:
            Content-Disposition: {$ref: "#/components/headers/ContentDisposition"}
          content:
            text/plain:
              schema: {type: string}
        "400":
          description: "`n` is not an integer >= 0 (\"Validation failed\", field `n`)."
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404":
          description: No job with this id, or the job has no snapshot n.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/snapshots/{n}.vtk:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - $ref: "#/components/parameters/SnapshotIndex"
    get:
      tags: [jobs]
      operationId: getJobSnapshotVtk
      summary: One snapshot as legacy VTK POLYDATA (ParaView, VisIt)
      description: |
        ASCII legacy VTK 3.0: the particles as POINTS (z = 0) with one
        VERTICES cell each, and POINT_DATA `radius` (SCALARS, d_i/2 per disk),
        `psi6` (a FIELD array, |psi_6,i|: every reader reads it, a second SCALARS
        only when asked to read all) and `velocity` (VECTORS, z = 0). The title line names the index, period, time and y_b.
        Positions in the vessel frame: x from the left wall, y - y_b(t) above
        the bottom (at the samples t_n = 3T/4 + nT the bottom is at y_b = 0 up to
        rounding; the settled frame, index 0, has y_b = b). Velocities are the
        lab-frame ones of the JSON snapshot. Particle ids are the index in the
        JSON arrays + 1. Every number is printed with `%.17g` and reads back
        to the same double.

        `curl -o snapshot-2.vtk http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/snapshots/2.vtk`
      responses:
        "200":
          description: The file.
          headers:
            Content-Disposition: {$ref: "#/components/headers/ContentDisposition"}
          content:
            text/plain:
              schema: {type: string}
        "400":
          description: "`n` is not an integer >= 0 (\"Validation failed\", field `n`)."
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404":
          description: No job with this id, or the job has no snapshot n.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/snapshots/{n}.csv:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - $ref: "#/components/parameters/SnapshotIndex"
    get:
      tags: [jobs]
      operationId: getJobSnapshotCsv
      summary: One snapshot as CSV (pandas, gnuplot)
      description: |
        Columns `id,x,y,vx,vy,radius,psi6`, a row per particle, no index column: the
        numbers of the JSON snapshot (psi6: its psi6_local) (lab frame, y_b in the snapshot list),
        printed with `%.17g`, so `pandas.read_csv(url, float_precision="round_trip")`
        reads them back bit for bit. Also served by `/snapshots/{n}` with
        `Accept: text/csv`.

        `curl -o snapshot-2.csv http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/snapshots/2.csv`
      responses:
        "200":
          description: The file.
          headers:
            Content-Disposition: {$ref: "#/components/headers/ContentDisposition"}
          content:
            text/csv:
              schema: {type: string}
        "400":
          description: "`n` is not an integer >= 0 (\"Validation failed\", field `n`)."
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404":
          description: No job with this id, or the job has no snapshot n.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/jobs/{id}/snapshots/{n}:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - $ref: "#/components/parameters/SnapshotIndex"
    get:
      tags: [jobs]
      operationId: getJobSnapshot
      summary: One snapshot with every particle's position and velocity
      description: |
        With `Accept: text/csv` (and application/json not preferred) the
        body is `/snapshots/{n}.csv`'s.

        ```sh
        curl http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/snapshots/2
        curl -H 'Accept: text/csv' http://127.0.0.1:8080/v1/jobs/3f2a9c0d41b7e8a65c12/snapshots/2
        ```
      responses:
        "200":
          description: The snapshot.
          headers:
            Vary: {$ref: "#/components/headers/VaryAccept"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Snapshot"}
            text/csv:
              schema: {type: string}
        "400":
          description: "`n` is not an integer >= 0 (\"Validation failed\", field `n`)."
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404":
          description: No job with this id, or the job has no snapshot n.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/params:
    get:
      tags: [jobs]
      operationId: listParams
      summary: Every run parameter with its type, default and help
      description: |
        The parameters of `JobParams`, as the server knows them, with the
        same type, default and allowed values (a number's `minimum` or
        `exclusiveMinimum` and `maximum` or `exclusiveMaximum`, a text's
        `enum`). A default that is derived from other parameters ("from e,
        t_col") has `default` null and says how in `default_text`.

        `curl http://127.0.0.1:8080/v1/params`
      responses:
        "200":
          description: The parameters.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/ParamList"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}

  /v1/sweeps:
    post:
      tags: [sweeps]
      operationId: createSweep
      summary: Submit a parameter sweep
      description: |
        Queues one job per combination of the swept values of `gamma`,
        `seeds`, `restitution` and `collision_time`, every other parameter
        from `base`. An axis not swept takes its value from `base` (or the
        default). Each child is an ordinary job (its `sweep_id` names the
        sweep) and is checked against the same limits; a sweep has at most
        2000 children.

        ```sh
        curl --json '{"base": {"particles": 100, "periods_measure": 200}, "gamma": {"from": 1.0, "to": 2.0, "step": 0.1}, "seeds": 4}' http://127.0.0.1:8080/v1/sweeps
        ```
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        required: false
        content:
          application/json:
            schema: {$ref: "#/components/schemas/SweepRequest"}
            example: {base: {periods_transient: 50, periods_measure: 100}, gamma: [1.2, 1.6, 2.0], seeds: 3}
      responses:
        "201":
          description: The sweep and its children were queued.
          headers:
            Location:
              description: The sweep's path, `/v1/sweeps/{id}`.
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Sweep"}
        "200":
          description: The Idempotency-Key was used before with the same sweep; that sweep.
          headers:
            Location:
              description: The sweep's path, `/v1/sweeps/{id}`.
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Sweep"}
        "400":
          description: |
            The body is not JSON; a member or an axis is invalid, or a child's
            parameters are ("Validation failed"; fields as `gamma`, `seeds`,
            `gamma.step` or `base.particles`); too many combinations (at most
            2000, and never more than the queue holds, `--max-queued`); a child
            is beyond this server's limits ("Limit exceeded"); or the
            Idempotency-Key is not 1 to 255 visible ASCII characters.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/IdempotencyKeyReused"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}
    get:
      tags: [sweeps]
      operationId: listSweeps
      summary: List sweeps, newest first
      description: |
        Pages like `GET /v1/jobs`; the sweeps listed carry no `curves`.

        `curl 'http://127.0.0.1:8080/v1/sweeps?limit=10'`
      parameters:
        - name: limit
          in: query
          description: Sweeps on one page.
          schema: {type: integer, minimum: 1, maximum: 100, default: 20}
        - name: page_token
          in: query
          description: The `next_page_token` of the page before; opaque.
          schema: {type: string}
      responses:
        "200":
          description: One page of sweeps.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/SweepList"}
        "400":
          description: "`limit` or `page_token` is not a valid value (\"Validation failed\")."
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/sweeps/{id}:
    parameters:
      - $ref: "#/components/parameters/SweepId"
    get:
      tags: [sweeps]
      operationId: getSweep
      summary: A sweep with its progress, J and R per point and its Gamma_c estimate
      description: |
        `curl http://127.0.0.1:8080/v1/sweeps/9b1e0c7d2a4f6e8b3c5d`
      responses:
        "200":
          description: The sweep.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Sweep"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/SweepNotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/sweeps/{id}:cancel:
    parameters:
      - $ref: "#/components/parameters/SweepId"
    post:
      tags: [sweeps]
      operationId: cancelSweep
      summary: Cancel every unfinished child of a sweep
      description: |
        Queued children are cancelled at once, running ones within about a
        period; finished ones keep their results. Cancelling a finished sweep
        changes nothing (200).

        `curl -X POST http://127.0.0.1:8080/v1/sweeps/9b1e0c7d2a4f6e8b3c5d:cancel`
      responses:
        "200":
          description: The sweep after the request.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Sweep"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/SweepNotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/sweeps/{id}/J.svg:
    parameters:
      - $ref: "#/components/parameters/SweepId"
    get:
      tags: [sweeps]
      operationId: getSweepJSvg
      summary: J against Gamma of a sweep's first curve, as an SVG picture
      description: |
        Seed means with their spread, and the hinge fit and Gamma_c once found.

        `curl -o J.svg http://127.0.0.1:8080/v1/sweeps/9b1e0c7d2a4f6e8b3c5d/J.svg`
      responses:
        "200":
          description: The picture.
          content:
            image/svg+xml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/SweepNotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/SweepWithoutPoints"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/sweeps/{id}/R.svg:
    parameters:
      - $ref: "#/components/parameters/SweepId"
    get:
      tags: [sweeps]
      operationId: getSweepRSvg
      summary: R against Gamma of a sweep's first curve, as an SVG picture
      description: |
        `curl -o R.svg http://127.0.0.1:8080/v1/sweeps/9b1e0c7d2a4f6e8b3c5d/R.svg`
      responses:
        "200":
          description: The picture.
          content:
            image/svg+xml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/SweepNotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/SweepWithoutPoints"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/sweeps/{id}/table.csv:
    parameters:
      - $ref: "#/components/parameters/SweepId"
    get:
      tags: [sweeps]
      operationId: getSweepTableCsv
      summary: A sweep's results as one CSV table
      description: |
        Columns `kind`, every parameter that differs between the sweep's
        jobs (seed apart), then `seed,job_id,state,J,R,J_std,R_std,count,psi6_settled,psi6_settled_std`.
        A point is one combination of the varying parameters. Each point has
        a row of `kind` `run` for each of its jobs (seed, job, state and, once
        succeeded, its J, R and psi6_settled), then a row of `kind` `mean` with the mean and
        the sample standard deviation over its succeeded jobs and their
        `count`, as in the sweep's curves. Empty cells are absent values (NaN
        in pandas). Numbers printed with `%.17g`.

        `curl -o table.csv http://127.0.0.1:8080/v1/sweeps/9b1e0c7d2a4f6e8b3c5d/table.csv`
      responses:
        "200":
          description: The table.
          headers:
            Content-Disposition: {$ref: "#/components/headers/ContentDisposition"}
          content:
            text/csv:
              schema: {type: string}
        "404": {$ref: "#/components/responses/SweepNotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/onsets:
    post:
      tags: [onsets]
      operationId: createOnset
      summary: Start an adaptive onset study
      description: |
        Looks for Gamma_c in the range `gamma.from`-`gamma.to`: queues a coarse
        sweep (`gamma.points` values, `seeds` seeds each), then, each time
        all its runs have finished, places the next round of runs where
        they shrink the Gamma_c band most (at quantiles of the bootstrap
        distribution of Gamma_c; a quantile on a measured Gamma adds seeds
        there), until the band (16th-84th percentiles, `method`, default
        hinge_J2_window) is at most `tolerance` wide with measured points
        within `tolerance` on both sides of Gamma_c (the one above with a
        J2_corrected above 3 standard errors) and Gamma_c moved by at
        most `tolerance` / 2 since the previous round, or the budget is spent
        (docs/statistics.md, "The adaptive onset study"). Each run is an
        ordinary job of `base` with its gamma and seed, checked against the
        same limits; the study and every decision are kept in the database,
        so it goes on after a restart.

        ```sh
        curl --json '{"base": {"periods_measure": 400}, "gamma": {"from": 1.0, "to": 2.0}, "tolerance": 0.03, "budget": {"max_runs": 100}}' http://127.0.0.1:8080/v1/onsets
        ```
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/OnsetRequest"}
            example: {base: {periods_transient: 200, periods_measure: 400}, gamma: {from: 1.0, to: 2.0, points: 6}, seeds: 2, tolerance: 0.03, budget: {max_runs: 120}}
      responses:
        "201":
          description: The study and its coarse round were queued.
          headers:
            Location:
              description: The study's path, `/v1/onsets/{id}`.
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Onset"}
        "200":
          description: The Idempotency-Key was used before with the same study; that study.
          headers:
            Location:
              description: The study's path, `/v1/onsets/{id}`.
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Onset"}
        "400":
          description: |
            The body is not JSON; a member is unknown or out of its range
            ("Validation failed", fields as `gamma.from`, `gamma.points`,
            `seeds`, `tolerance`, `runs_per_round`, `budget.max_runs`,
            `budget.max_particle_steps` or `base.particles`, each message with
            the allowed range); the coarse round is larger than the budget or
            the queue; a run is beyond this server's limits ("Limit
            exceeded"); or the Idempotency-Key is not 1 to 255 visible ASCII
            characters.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/IdempotencyKeyReused"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}
    get:
      tags: [onsets]
      operationId: listOnsets
      summary: List onset studies, newest first
      description: |
        Pages like `GET /v1/jobs`; the studies listed carry no `points` or `history`.

        `curl 'http://127.0.0.1:8080/v1/onsets?limit=10'`
      parameters:
        - name: limit
          in: query
          description: Studies on one page.
          schema: {type: integer, minimum: 1, maximum: 100, default: 20}
        - name: page_token
          in: query
          description: The `next_page_token` of the page before; opaque.
          schema: {type: string}
      responses:
        "200":
          description: One page of studies.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/OnsetList"}
        "400":
          description: "`limit` or `page_token` is not a valid value (\"Validation failed\")."
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/onsets/{id}:
    parameters:
      - $ref: "#/components/parameters/OnsetId"
    get:
      tags: [onsets]
      operationId: getOnset
      summary: An onset study with its progress, points, current Gamma_c and the band of every round
      description: |
        `curl http://127.0.0.1:8080/v1/onsets/28d8daeb98ce306b157f`
      responses:
        "200":
          description: The study.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Onset"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/OnsetNotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /v1/onsets/{id}:cancel:
    parameters:
      - $ref: "#/components/parameters/OnsetId"
    post:
      tags: [onsets]
      operationId: cancelOnset
      summary: Cancel an onset study
      description: |
        As a sweep's cancel: queued runs are cancelled at once, running ones
        within about a period, finished ones keep their results; no further
        round is placed. Cancelling a finished study changes nothing (200).

        `curl -X POST http://127.0.0.1:8080/v1/onsets/28d8daeb98ce306b157f:cancel`
      responses:
        "200":
          description: The study after the request.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Onset"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/OnsetNotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "503": {$ref: "#/components/responses/ServiceUnavailable"}

  /:
    get:
      tags: [web]
      operationId: getWebPage
      summary: The web page that submits, follows and shows jobs and sweeps
      description: |
        Open http://127.0.0.1:8080/ in a browser, or `curl http://127.0.0.1:8080/`.
        Needs no token, like its script, modules and style sheet: it holds no data,
        and the page asks for the token and sends it with its own requests.
      security: []
      responses:
        "200":
          description: The page.
          content:
            text/html:
              schema: {type: string}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}

  /app.js:
    get:
      tags: [web]
      operationId: getWebScript
      summary: The web page's script, the entry module that imports the others
      description: |
        `curl http://127.0.0.1:8080/app.js`. Needs no token. The page loads it
        as a JavaScript module (`<script type="module">`); it imports the other
        modules by relative paths, each a file of `web/` served at its path.
      security: []
      responses:
        "200":
          description: The script.
          content:
            text/javascript:
              schema: {type: string}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}

  /{module}.js:
    get:
      tags: [web]
      operationId: getWebModule
      summary: A module of the web page (the API client, the snapshot player, ...)
      description: |
        `curl http://127.0.0.1:8080/api.js`. Needs no token. Every `.js` file at
        the top of `web/` is served here; `/app.js` imports them.
      security: []
      parameters:
        - name: module
          in: path
          required: true
          description: The file's name without `.js`, e.g. `api`, `player`, `svg`.
          schema: {type: string, maxLength: 32}
      responses:
        "200":
          description: The module.
          content:
            text/javascript:
              schema: {type: string}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}

  /views/{view}.js:
    get:
      tags: [web]
      operationId: getWebView
      summary: A view of the web page (the overview, a job's page, a sweep's page)
      description: |
        `curl http://127.0.0.1:8080/views/job.js`. Needs no token. Every `.js`
        file of `web/views/` is served here; each exports the `render` function
        of one page of the web page's router.
      security: []
      parameters:
        - name: view
          in: path
          required: true
          description: The file's name without `.js`, e.g. `overview`, `job`, `sweep`.
          schema: {type: string, maxLength: 32}
      responses:
        "200":
          description: The module.
          content:
            text/javascript:
              schema: {type: string}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}

  /style.css:
    get:
      tags: [web]
      operationId: getWebStyle
      summary: The web page's style sheet
      description: |
        `curl http://127.0.0.1:8080/style.css`. Needs no token.
      security: []
      responses:
        "200":
          description: The style sheet.
          content:
            text/css:
              schema: {type: string}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}

components:
  securitySchemes:
    bearerAuth:
      type: http
      scheme: bearer
      description: |
        The token the server was started with (`grainflow serve --token-file`,
        or `GRAINFLOW_TOKEN`). Only needed when the server has one.

  parameters:
    JobId:
      name: id
      in: path
      required: true
      description: The job's id, as returned when it was created.
      schema: {type: string, pattern: "^[A-Za-z0-9_-]{1,64}$"}
      example: 3f2a9c0d41b7e8a65c12
    SnapshotIndex:
      name: "n"
      in: path
      required: true
      description: The snapshot's index, as in the snapshot list.
      schema: {type: integer, minimum: 0}
    SweepId:
      name: id
      in: path
      required: true
      description: The sweep's id, as returned when it was created.
      schema: {type: string, pattern: "^[A-Za-z0-9_-]{1,64}$"}
      example: 9b1e0c7d2a4f6e8b3c5d
    OnsetId:
      name: id
      in: path
      required: true
      description: The onset study's id, as returned when it was created.
      schema: {type: string, pattern: "^[A-Za-z0-9_-]{1,64}$"}
      example: 28d8daeb98ce306b157f
    IdempotencyKey:
      name: Idempotency-Key
      in: header
      required: false
      description: |
        A key of the client's choosing that makes the request safe to retry:
        the same key with the same parameters returns the first job (200).
      schema: {type: string, minLength: 1, maxLength: 255, pattern: "^[!-~]+$"}
      example: study-7-run-1

  headers:
    RetryAfter:
      description: Seconds to wait before trying again.
      schema: {type: integer, minimum: 0}
    ContentDisposition:
      description: "`attachment` with the file's name, e.g. `3f2a9c0d41b7e8a65c12-snapshot-2.dump`."
      schema: {type: string}
    VaryAccept:
      description: "`Accept`: the body is JSON or CSV by the Accept header."
      schema: {type: string, const: Accept}

  responses:
    Unauthorized:
      description: |
        The server has a token and the request has no `Authorization: Bearer`
        header with it.
      headers:
        WWW-Authenticate:
          description: "`Bearer`"
          schema: {type: string, const: Bearer}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    NotFound:
      description: No job with this id.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    SweepNotFound:
      description: No sweep with this id.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    OnsetNotFound:
      description: No onset study with this id.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    SweepWithoutPoints:
      description: The sweep has no points to draw.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    MethodNotAllowed:
      description: |
        The path exists but not with the method used (e.g. `PUT /v1/jobs`); the
        `Allow` header lists the methods it has. (A response to the other
        methods, listed with every operation as OpenAPI has no other place for it.)
      headers:
        Allow:
          description: The methods of this path, e.g. `POST, GET`.
          schema: {type: string}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    NotFinished:
      description: |
        The job has not succeeded: it is queued or running (its data exist once
        it has succeeded), or it failed or was cancelled (it has none).
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    LengthRequired:
      description: The request has a `Transfer-Encoding` (a chunked body); send a Content-Length.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    PayloadTooLarge:
      description: The body is larger than this server's limit (64 KiB by default).
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    UnsupportedMediaType:
      description: |
        The body's Content-Type is not JSON (`application/json` or `*/*+json`);
        use `curl --json`, not `curl -d`.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    IdempotencyKeyReused:
      description: The Idempotency-Key was used before with other parameters.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    ServiceUnavailable:
      description: |
        The queue is full ("Queue full", on POST /v1/jobs and /v1/sweeps: the
        detail says how many jobs wait and how many must start first), or the database
        could not complete the request (busy, locked, read-only, full disk or over a
        file-size limit; the detail is generic, `request_id` names the log line with
        the full error); nothing was changed. Retry after the seconds of `Retry-After`.
        Any other failure of the service is a 500 "Internal error" with a `request_id`.
      headers:
        Retry-After: {$ref: "#/components/headers/RetryAfter"}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}

  schemas:
    Health:
      type: object
      required: [status]
      additionalProperties: false
      properties:
        status: {type: string, const: ok}

    JobState:
      type: string
      enum: [queued, running, succeeded, failed, cancelled]
      description: |
        queued, then running, then one of the terminal states succeeded,
        failed or cancelled. A running job whose server stops goes back to queued.

    JobParams:
      type: object
      additionalProperties: false
      description: |
        The run parameters (docs/model.md; mass m = 1, lengths in the unit of the
        diameter). Every one is optional. The contact is given either by
        `restitution` and `collision_time` or by `stiffness` and `damping`
        (with damping^2 < 2 stiffness), the vibration by `gamma` or by
        `omega0`; with `gravity` 0, `omega0` is required. Further checks:
        `width` and `lattice_spacing` at least `diameter`, `dt_max` at most
        t_col/10, `side_damping` and `bottom_damping` below 1/dt_max.
        Integers may be written as 10.0. In a Job, `params` holds the
        parameters as used, the derived defaults filled in.
      properties:
        particles:
          type: integer
          description: number of disks N
          default: 100
          minimum: 1
          maximum: 1000000
        width:
          type: number
          description: vessel width W between the side walls
          default: 26
          exclusiveMinimum: 0
          maximum: 1000000
        diameter:
          type: number
          description: disk diameter d
          default: 2
          exclusiveMinimum: 0
          maximum: 1000
        restitution:
          type: number
          description: restitution coefficient e of a head-on collision
          default: 0.9
          exclusiveMinimum: 0
          maximum: 1
        collision_time:
          type: number
          description: duration t_col of a head-on collision
          default: 0.1
          exclusiveMinimum: 0
          maximum: 10
        stiffness:
          type: number
          description: |
            contact stiffness k (give with damping, instead of restitution and
            collision_time). Default: from e, t_col.
          exclusiveMinimum: 0
          maximum: 1000000000000
        damping:
          type: number
          description: "contact damping eta (give with stiffness). Default: from e, t_col."
          minimum: 0
          maximum: 1000000
        side_damping:
          type: number
          description: damping eta_w of the side walls
          default: 20
          minimum: 0
          maximum: 1000000
        bottom_damping:
          type: number
          description: "damping eta_w of the bottom. Default: eta, the contact damping."
          minimum: 0
          maximum: 1000000
        amplitude:
          type: number
          description: vibration amplitude b
          default: 1.1
          exclusiveMinimum: 0
          maximum: 1000
        gamma:
          type: number
          description: dimensionless acceleration Gamma = b omega0^2 / g
          default: 1.44
          exclusiveMinimum: 0
          maximum: 1000
        omega0:
          type: number
          description: "angular frequency of the vibration (instead of gamma). Default: from gamma."
          exclusiveMinimum: 0
          maximum: 10000
        gravity:
          type: number
          description: gravitational acceleration g
          default: 1
          minimum: 0
          maximum: 1000
        alpha:
          type: number
          description: largest displacement of any particle in one step
          default: 0.01
          exclusiveMinimum: 0
          maximum: 10
        dt_max:
          type: number
          description: "largest time step. Default: t_col/50."
          exclusiveMinimum: 0
          maximum: 1
        integrator:
          type: string
          description: "time integrator: verlet or euler"
          enum: [verlet, euler]
          default: verlet
        periods_transient:
          type: integer
          description: vibration periods before measuring
          default: 200
          minimum: 0
          maximum: 100000
        periods_measure:
          type: integer
          description: measured intervals M (one period each)
          default: 400
          minimum: 1
          maximum: 100000
        snapshot_every:
          type: integer
          description: periods between snapshots at the sampling phase; 0 keeps the settled state only
          default: 10
          minimum: 0
          maximum: 100000
        seed:
          type: integer
          description: seed of the initial random velocities (below 2^53, so that every JSON reader keeps it exact)
          default: 1
          minimum: 0
          maximum: 9007199254740991
        threads:
          type: integer
          description: |
            threads that step the run (worth it from N ~ 1e4); the results
            are the same bits for any count
          default: 1
          minimum: 1
          maximum: 64
        checkpoint_every:
          type: integer
          description: periods between checkpoints a run can resume from bit-identically; 0 takes none
          default: 20
          minimum: 0
          maximum: 100000
        lattice_spacing:
          type: number
          description: spacing of the initial square lattice
          default: 2.2
          exclusiveMinimum: 0
          maximum: 1000
        initial_speed:
          type: number
          description: largest initial velocity component
          default: 0.1
          minimum: 0
          maximum: 1000
        settle_energy:
          type: number
          description: settling ends when the kinetic energy per particle is below this
          default: 0.000001
          minimum: 0
          maximum: 1000
        settle_time_max:
          type: number
          description: longest settling time
          default: 300
          minimum: 0
          maximum: 1000000
        size_distribution:
          type: string
          description: |
            disk diameters: mono (all d), uniform (in d (1 - size_dispersity,
            1 + size_dispersity)) or bidisperse (size_ratio, small_fraction);
            d is their number mean, drawn from a stream of the seed of their own
          enum: [mono, uniform, bidisperse]
          default: mono
        size_dispersity:
          type: number
          description: "uniform only (> 0 with another distribution is refused): the half-width of d_i / d"
          default: 0
          minimum: 0
          maximum: 0.5
        size_ratio:
          type: number
          description: "bidisperse: the large to small diameter ratio (the number mean stays d)"
          default: 1.2
          minimum: 1
          maximum: 3
        small_fraction:
          type: number
          description: "bidisperse: the number fraction of small disks, rounded to whole disks"
          default: 0.5
          minimum: 0
          maximum: 1
        mass:
          type: string
          description: |
            disk masses: unit (1 each: every pair has e and t_col) or area
            (m_i = (d_i/d)^2: e and t_col follow from the pair's reduced mass)
          enum: [unit, area]
          default: unit
        initial_state:
          type: string
          description: "the start before settling: lattice (a loose square lattice) or random (random sequential deposition from above)"
          enum: [lattice, random]
          default: lattice

    Job:
      type: object
      required: [id, state, params, progress, created_at, started_at, finished_at, attempts, cancel_requested, links,
                 sweep_id, onset_id]
      additionalProperties: false
      properties:
        id:
          type: string
          description: "Opaque; 32 lowercase hex digits today (128 random bits from the OS)."
        state: {$ref: "#/components/schemas/JobState"}
        params: {$ref: "#/components/schemas/JobParams"}
        progress:
          type: object
          required: [fraction, periods_done, periods_total]
          additionalProperties: false
          properties:
            fraction: {type: number, minimum: 0, maximum: 1, description: "of the vibrated periods"}
            periods_done: {type: integer, minimum: 0}
            periods_total: {type: integer, minimum: 0, description: "periods_transient + periods_measure"}
        created_at: {type: string, format: date-time, description: "RFC 3339, UTC, milliseconds"}
        started_at: {type: [string, "null"], format: date-time, description: "null until a worker took it"}
        finished_at: {type: [string, "null"], format: date-time, description: "null until it ended"}
        attempts: {type: integer, minimum: 0, description: "how often a worker took it up"}
        cancel_requested: {type: boolean}
        links:
          type: object
          required: [self, result, flow, snapshots]
          additionalProperties: false
          properties:
            self: {type: string}
            result: {type: string}
            flow: {type: string}
            snapshots: {type: string}
        sweep_id: {type: [string, "null"], description: "The sweep that created it; null for a job submitted alone."}
        onset_id: {type: [string, "null"], description: "The onset study that created it; null otherwise."}
        error: {type: string, description: "Why it failed; present only when `state` is failed."}

    JobList:
      type: object
      required: [jobs, next_page_token]
      additionalProperties: false
      properties:
        jobs:
          type: array
          items: {$ref: "#/components/schemas/Job"}
        next_page_token:
          type: [string, "null"]
          description: The `page_token` of the next page; null on the last page.

    Result:
      type: object
      required: [id, J, R, Ybar, surface_height, psi6_settled, psi6_global_settled, psi6_mean, psi6_stderr, derived, settling, steps, speed_limited_steps,
                 neighbor_builds, sim_time, snapshots, wall_seconds]
      additionalProperties: false
      properties:
        id: {type: string}
        J: {type: number, description: "strength of the convection: sqrt of the sum of |J(X,Y)|^2"}
        J_stderr:
          type: [number, "null"]
          description: standard error of J by blocking over the measured periods (docs/statistics.md); null with fewer than 16 blocks
        J_corrected:
          type: [number, "null"]
          description: sqrt(max(J2_corrected, 0)), J with the noise of the finite run taken out
        J_corrected_stderr: {type: [number, "null"], description: "sqrt(max(J2_corrected, 0) + J2_corrected_stderr) - J_corrected"}
        J2_corrected:
          type: [number, "null"]
          description: J^2 minus the sum over cells of the estimated variance of the cell's mean flow; signed, so that averages over seeds stay unbiased
        J2_corrected_stderr: {type: [number, "null"]}
        R: {type: number, description: "radius of the convection rolls: the spread of J(Y) above Ybar"}
        R_stderr: {type: [number, "null"], description: "standard error of R by blocking"}
        R_corrected: {type: [number, "null"], description: "R with the weights J(Y)_corrected"}
        statistics: {$ref: "#/components/schemas/RunStatistics"}
        Ybar: {type: integer, description: "the row of the static surface"}
        surface_height: {type: number, description: "the static surface height h_s above the bottom"}
        psi6_settled:
          type: number
          minimum: 0
          description: "bond-orientational order of the settled bed: the mean over disks of |psi_6,i| (docs/model.md), in [0, 1]"
          maximum: 1
        psi6_global_settled: {type: number, minimum: 0, description: "|mean over disks of psi_6,i| of the settled bed"}
        psi6_mean: {type: number, minimum: 0, description: "the mean |psi_6,i| averaged over the measured samples t_n"}
        psi6_stderr: {type: [number, "null"], description: "standard error of psi6_mean by blocking; null with fewer than 16 samples"}
        derived: {$ref: "#/components/schemas/Derived"}
        settling: {$ref: "#/components/schemas/Settling"}
        steps: {type: integer, minimum: 0, description: "all steps, settling included"}
        speed_limited_steps: {type: integer, minimum: 0, description: "steps where alpha / max|v| < dt_max"}
        neighbor_builds: {type: integer, minimum: 0}
        sim_time: {type: number, description: "vibration time simulated"}
        snapshots: {type: integer, minimum: 0}
        wall_seconds: {type: number, description: "not part of the deterministic result"}

    RunStatistics:
      type: object
      description: How the error bars were obtained (docs/statistics.md).
      required: [valid, block_periods, blocks, J_plateau, R_plateau, noise, noise_blocks, noise_block_periods]
      additionalProperties: false
      properties:
        valid: {type: boolean, description: "at least 16 complete blocks: the error bars and corrected values are given"}
        block_periods: {type: integer, minimum: 1, description: "periods per block (the blocks start at 1 and double to keep 32-64)"}
        blocks: {type: integer, minimum: 0, description: "complete blocks"}
        J_plateau: {type: boolean, description: "the blocking plateau rule was met for J; false: the largest error of the levels with >= 16 blocks"}
        R_plateau: {type: boolean}
        noise: {type: [number, "null"], description: "the sum of per-cell variances subtracted from J^2"}
        noise_blocks: {type: integer, minimum: 0}
        noise_block_periods: {type: integer, minimum: 0}

    Derived:
      type: object
      description: The quantities derived from the parameters (docs/model.md).
      required: [k, eta, omega, e, t_col, eta_side, eta_bottom, b, Gamma, omega0, T, dt_max, columns]
      additionalProperties: false
      properties:
        k: {type: number, description: "contact stiffness"}
        eta: {type: number, description: "contact damping"}
        omega: {type: number, description: "sqrt(2k - eta^2), the head-on collision frequency"}
        e: {type: number, description: "restitution"}
        t_col: {type: number, description: "collision time"}
        eta_side: {type: number}
        eta_bottom: {type: number}
        b: {type: number, description: "amplitude"}
        Gamma:
          type: [number, "null"]
          description: b omega0^2 / g; null (infinite) when gravity is 0
        omega0: {type: number}
        T: {type: number, description: "the vibration period 2 pi / omega0"}
        dt_max: {type: number}
        columns: {type: integer, minimum: 1, description: "cells across the vessel: floor(W/d)"}

    Settling:
      type: object
      required: [time, energy, converged, steps]
      additionalProperties: false
      properties:
        time: {type: number, description: "how long it took"}
        energy: {type: number, description: "kinetic energy per particle at its end"}
        converged: {type: boolean, description: "energy fell below settle_energy before settle_time_max"}
        steps: {type: integer, minimum: 0}

    Flow:
      type: object
      required: [id, cell_size, columns, rows, cells, row_flow, Ybar, J]
      additionalProperties: false
      properties:
        id: {type: string}
        cell_size: {type: number, description: "the side of a cell, one diameter"}
        columns: {type: integer, minimum: 1}
        rows: {type: integer, minimum: 0}
        cells:
          type: array
          description: rows x columns cells, row by row from the bottom (Y), then X
          items:
            type: object
            required: ["X", "Y", jx, jy]
            additionalProperties: false
            properties:
              "X": {type: integer, minimum: 0}
              "Y": {type: integer, minimum: 0}
              jx: {type: number}
              jy: {type: number}
              jx_stderr: {type: number, description: "standard error of jx (absent for jobs run before error bars existed)"}
              jy_stderr: {type: number}
              significant: {type: boolean, description: "|J(X,Y)|^2 > 4 (jx_stderr^2 + jy_stderr^2)"}
        row_flow:
          type: array
          description: J(Y), one value per row
          items: {type: number}
        row_flow_corrected:
          type: array
          description: J(Y) with the noise taken out, sqrt(max(0, J(Y)^2 - sum of the row's cell variances))
          items: {type: number}
        Ybar: {type: integer}
        J: {type: number}

    SnapshotMeta:
      type: object
      required: [index, period, time, bottom_y, particles, kind, href]
      additionalProperties: false
      properties:
        index: {type: integer, minimum: 0}
        period: {type: integer, minimum: -1, description: "the sample n of t_n = 3T/4 + nT; -1 for the settled state"}
        time: {type: number, description: "vibration time t; 0 for the settled state"}
        bottom_y: {type: number, description: "the height y_b of the bottom at that time"}
        particles: {type: integer, minimum: 0}
        kind: {type: string, enum: [settled, sample]}
        href: {type: string, description: "the snapshot's path, /v1/jobs/{id}/snapshots/{index}"}

    SnapshotList:
      type: object
      required: [id, snapshots]
      additionalProperties: false
      properties:
        id: {type: string}
        snapshots:
          type: array
          items: {$ref: "#/components/schemas/SnapshotMeta"}

    Snapshot:
      type: object
      required: [id, index, period, time, bottom_y, particles, kind, x, y, vx, vy, radius, psi6, psi6_global, psi6_local]
      additionalProperties: false
      properties:
        id: {type: string}
        index: {type: integer, minimum: 0}
        period: {type: integer, minimum: -1}
        time: {type: number}
        bottom_y: {type: number}
        particles: {type: integer, minimum: 0}
        kind: {type: string, enum: [settled, sample]}
        x: {type: array, items: {type: number}, description: "positions, one per particle"}
        y: {type: array, items: {type: number}}
        vx: {type: array, items: {type: number}, description: "velocities, one per particle"}
        vy: {type: array, items: {type: number}}
        radius:
          type: array
          items: {type: number, exclusiveMinimum: 0}
          description: "d_i / 2, one per particle (d/2 for every disk of a snapshot stored before sizes were)"
        psi6: {type: number, minimum: 0, maximum: 1, description: "the mean over disks of |psi_6,i| (docs/model.md)"}
        psi6_global: {type: number, minimum: 0, description: "|mean over disks of psi_6,i|"}
        psi6_local:
          type: array
          items: {type: number, minimum: 0, maximum: 1}
          description: |
            |psi_6,i|, one per particle, 0 for a disk without neighbour;
            recomputed from x, y, radius when served.

    ParamList:
      type: object
      required: [params]
      additionalProperties: false
      properties:
        params:
          type: array
          items:
            type: object
            required: [name, type, default, default_text, help]
            additionalProperties: false
            properties:
              name: {type: string}
              type: {type: string, enum: [integer, number, string]}
              default:
                type: [number, string, "null"]
                description: null when the default is derived from other parameters
              default_text: {type: string}
              help: {type: string}
              minimum: {type: number, description: "numbers: the smallest allowed value"}
              exclusiveMinimum: {type: number, description: "numbers: every allowed value is above it"}
              maximum: {type: number, description: "numbers: the largest allowed value"}
              exclusiveMaximum: {type: number, description: "numbers: every allowed value is below it"}
              enum:
                type: array
                items: {type: string}
                description: "text: the allowed values"

    SweepAxis:
      type: [array, object]
      description: |
        The values of a swept parameter: a list of numbers, or a range
        `{"from": 1.0, "to": 2.0, "step": 0.1}` (both ends included).
      items: {type: number}
      required: [from, to, step]
      additionalProperties: false
      properties:
        from: {type: number}
        to: {type: number}
        step: {type: number, exclusiveMinimum: 0}

    SweepRequest:
      type: object
      additionalProperties: false
      properties:
        base:
          $ref: "#/components/schemas/JobParams"
          description: The parameters every child shares; its gamma, seed, restitution, collision_time serve an axis not swept.
        gamma: {$ref: "#/components/schemas/SweepAxis"}
        restitution: {$ref: "#/components/schemas/SweepAxis"}
        collision_time: {$ref: "#/components/schemas/SweepAxis"}
        seeds:
          type: [integer, array]
          description: A count N (seeds 1 to N) or a list of seeds.
          minimum: 1
          items: {type: integer, minimum: 0}
        onset_method:
          type: string
          enum: [hinge_J2_window, hinge_J2_corrected, hinge_J]
          default: hinge_J2_window
          description: Which method's estimate `gamma_c` is (all are in `gamma_c_methods`; docs/statistics.md).

    Sweep:
      type: object
      required: [id, state, created_at, cancel_requested, spec, progress, links]
      additionalProperties: false
      properties:
        id: {type: string}
        state:
          $ref: "#/components/schemas/JobState"
          description: |
            From the children's: queued until one starts, running until all have
            ended, then cancelled (if cancelled or any child was), failed (if any
            child failed) or succeeded.
        created_at: {type: string, format: date-time}
        cancel_requested: {type: boolean}
        spec:
          type: object
          description: The sweep as understood, defaults filled in.
          required: [base, gamma, seeds, restitution, collision_time]
          additionalProperties: false
          properties:
            base: {$ref: "#/components/schemas/JobParams"}
            gamma: {type: array, items: {type: number}}
            seeds: {type: array, items: {type: integer}}
            restitution: {type: array, items: {type: number}}
            collision_time: {type: array, items: {type: number}}
            onset_method: {type: string, enum: [hinge_J2_window, hinge_J2_corrected, hinge_J], description: "present when the request gave it"}
        progress:
          type: object
          required: [fraction, jobs_total, jobs_finished, jobs_by_state]
          additionalProperties: false
          properties:
            fraction: {type: number, minimum: 0, maximum: 1}
            jobs_total: {type: integer, minimum: 0}
            jobs_finished: {type: integer, minimum: 0}
            jobs_by_state:
              type: object
              required: [queued, running, succeeded, failed, cancelled]
              additionalProperties: false
              properties:
                queued: {type: integer, minimum: 0}
                running: {type: integer, minimum: 0}
                succeeded: {type: integer, minimum: 0}
                failed: {type: integer, minimum: 0}
                cancelled: {type: integer, minimum: 0}
        links:
          type: object
          required: [self, J_svg, R_svg]
          additionalProperties: false
          properties:
            self: {type: string}
            J_svg: {type: string}
            R_svg: {type: string}
        curves:
          type: array
          description: |
            One curve per (restitution, collision_time), its points by gamma.
            Absent in the sweep list.
          items: {$ref: "#/components/schemas/SweepCurve"}

    SweepCurve:
      type: object
      required: [restitution, collision_time, points, gamma_c]
      additionalProperties: false
      properties:
        restitution: {type: number}
        collision_time: {type: number}
        points:
          type: array
          items:
            type: object
            required: [gamma, J, J_corrected, J2_corrected, R, R_corrected, psi6_settled, psi6_mean, jobs]
            additionalProperties: false
            properties:
              gamma: {type: number}
              J: {$ref: "#/components/schemas/SeedStats"}
              J_corrected:
                type: object
                description: sqrt(max(0, the seed mean of J2_corrected)), its error the band's upper half-width
                required: [mean, stderr, count]
                additionalProperties: false
                properties:
                  mean: {type: number}
                  stderr: {type: number}
                  count: {type: integer, minimum: 0}
              J2_corrected: {$ref: "#/components/schemas/SeedStats"}
              R: {$ref: "#/components/schemas/SeedStats"}
              R_corrected: {$ref: "#/components/schemas/SeedStats"}
              psi6_settled:
                $ref: "#/components/schemas/SeedStats"
                description: "the settled beds' mean |psi_6,i| over the seeds; stderr = std / sqrt(count)"
              psi6_mean:
                $ref: "#/components/schemas/SeedStats"
                description: "the runs' psi6_mean (over the measured samples) over the seeds, with their blocking errors"
              jobs: {type: array, items: {type: string}, description: "the ids of the point's jobs"}
        gamma_c:
          $ref: "#/components/schemas/GammaC"
          description: |
            The onset of convection by the sweep's onset_method (default
            hinge_J2_window). null until the sweep has succeeded, or with one
            gamma only.
        gamma_c_methods:
          type: [object, "null"]
          description: The estimate of every method, by name; null when gamma_c is.
          required: [hinge_J2_window, hinge_J2_corrected, hinge_J]
          additionalProperties: false
          properties:
            hinge_J2_window: {$ref: "#/components/schemas/GammaC"}
            hinge_J2_corrected: {$ref: "#/components/schemas/GammaC"}
            hinge_J: {$ref: "#/components/schemas/GammaC"}

    GammaC:
      type: [object, "null"]
      description: |
        An estimate of Gamma_c. hinge_J2_window (the default): the
        hinge_J2_corrected fit on the points up to each of the 3 smallest
        upper cut-offs whose fit has a significant rise seen at 2 or more
        Gammas above the kink, `value` the median cut-off's Gamma_c, the band
        pooled over the cut-offs' bootstraps, so that it holds the fit
        range's model error (J2_corrected rises faster than linearly above
        the onset) as well as the noise. hinge_J2_corrected: J2_corrected = J0 + A max(0,
        Gamma - Gamma_c) fitted to the seed means of the noise-corrected J^2,
        weighted by 1/stderr^2, its band the 16th-84th percentiles of a
        parametric bootstrap of the point means from their standard errors; it
        does not move with the run length. hinge_J: the same hinge on the seed
        means of J, unweighted, bootstrap over seeds (the method before issue
        10; J's finite-run noise moves it with the run length). `value`, `std`,
        `p16`, `p84`, `J0` and `slope` only when `found`. null where the sweep
        has not succeeded or has one gamma only.
      required: [found, method, description, reason]
      additionalProperties: false
      properties:
        found: {type: boolean}
        method: {type: string, enum: [hinge_J2_window, hinge_J2_corrected, hinge_J]}
        description: {type: string}
        reason: {type: string, description: "why no onset was found; empty when found"}
        value: {type: number}
        std: {type: number}
        p16: {type: number, description: "the band's low end"}
        p84: {type: number, description: "the band's high end"}
        J0: {type: number}
        slope: {type: number}
        first_significant_gamma:
          type: [number, "null"]
          description: hinge_J2_window and hinge_J2_corrected; the lowest Gamma from which every point's mean J2_corrected exceeds 2 standard errors
        cutoffs: {type: array, items: {type: number}, description: "hinge_J2_window only: the upper cut-offs of the pooled fits, increasing"}
        cutoff_gamma_c: {type: array, items: {type: number}, description: "hinge_J2_window only: Gamma_c fitted to the points up to each cut-off"}
        chi2: {type: number, description: "J2 methods, when found: the weighted chi^2 of the hinge fit (of the median cut-off's for hinge_J2_window)"}
        dof: {type: integer, description: "its degrees of freedom, the fit's points less 3"}
        misfit:
          type: boolean
          description: >-
            J2 methods, when found: chi2 exceeds dof + 3 sqrt(2 dof), so no straight hinge fits the
            points (as where J2_corrected jumps between two measured Gammas, in a polydisperse bed), and
            the bootstrap band would describe the misfit, not the onset. The band (p16-p84) is then
            `onset_bracket`, `value` its midpoint and `std` its width / sqrt(12) (docs/statistics.md)
        onset_bracket:
          type: array
          items: {type: number}
          description: "when misfit, two numbers: the last measured Gamma whose J2_corrected is not above 3 standard errors, and the lowest from which every point's is"

    SeedStats:
      type: object
      description: A quantity over the seeds of one point, of the children that succeeded.
      required: [mean, std, count]
      additionalProperties: false
      properties:
        mean: {type: number}
        std: {type: number, description: the sample standard deviation; 0 for one value}
        count: {type: integer, minimum: 0}
        stderr:
          type: number
          description: |
            The standard error of the mean: the larger of the between-seed
            std / sqrt(count) and the within-run sqrt(sum of the runs' stderr^2) / count
            (for quantities the runs report with errors; docs/statistics.md)
        stderr_between: {type: number}
        stderr_within: {type: number}

    SweepList:
      type: object
      required: [sweeps, next_page_token]
      additionalProperties: false
      properties:
        sweeps:
          type: array
          items: {$ref: "#/components/schemas/Sweep"}
        next_page_token: {type: [string, "null"]}

    OnsetRequest:
      type: object
      additionalProperties: false
      required: [gamma]
      properties:
        base:
          $ref: "#/components/schemas/JobParams"
          description: The parameters every run shares; gamma and seed are set by the study.
        gamma:
          type: object
          description: The range Gamma_c is looked for in, and the coarse grid over it (both ends included).
          required: [from, to]
          additionalProperties: false
          properties:
            from: {type: number}
            to: {type: number, description: "greater than from"}
            points: {type: integer, minimum: 3, maximum: 50, default: 6}
        seeds: {type: integer, minimum: 1, maximum: 20, default: 2, description: "runs at each coarse and each new point, and added at a measured one"}
        tolerance:
          type: number
          minimum: 0.001
          default: 0.02
          description: The widest band (p84 - p16) of Gamma_c that ends the study; at most gamma.to - gamma.from.
        runs_per_round: {type: integer, minimum: 1, maximum: 100, description: "runs placed per round, at least seeds; default 3 x seeds"}
        max_length:
          type: integer
          minimum: 1
          maximum: 16
          default: 4
          description: |
            The longest run, in multiples of base's periods_measure. Runs added at
            a measured Gamma whose error is the runs' own (within-run at least
            between-seed) measure twice the periods of its longest run so far,
            up to this; 1: only seeds. Lowered at creation to what this
            server's limits allow.
        method:
          type: string
          enum: [hinge_J2_window, hinge_J2_corrected]
          default: hinge_J2_window
          description: The Gamma_c estimator the study follows (GammaC; docs/statistics.md, "Model error").
        budget:
          type: object
          additionalProperties: false
          properties:
            max_runs: {type: integer, minimum: 1, maximum: 2000, default: 200, description: "at least gamma.points x seeds"}
            max_particle_steps: {type: number, exclusiveMinimum: 0, maximum: 1.0e+18, description: "particles x steps of all runs; a round is cut to what the mean run so far leaves room for"}

    Onset:
      type: object
      required: [id, state, created_at, finished_at, cancel_requested, spec, progress, gamma_c, outcome, links]
      additionalProperties: false
      properties:
        id: {type: string}
        state:
          $ref: "#/components/schemas/JobState"
          description: |
            queued until a run starts; running while rounds are placed and run;
            succeeded once it stopped (by tolerance, budget or no_onset, see
            `outcome`); failed if a run failed; cancelled once cancelled and
            every run has ended.
        created_at: {type: string, format: date-time}
        finished_at: {type: [string, "null"], format: date-time}
        cancel_requested: {type: boolean}
        spec:
          type: object
          description: The study as understood, defaults filled in.
          required: [base, gamma, seeds, tolerance, runs_per_round, budget, method]
          additionalProperties: false
          properties:
            base: {$ref: "#/components/schemas/JobParams"}
            gamma:
              type: object
              required: [from, to, points]
              additionalProperties: false
              properties:
                from: {type: number}
                to: {type: number}
                points: {type: integer}
            seeds: {type: integer}
            tolerance: {type: number}
            runs_per_round: {type: integer}
            max_length: {type: integer, description: "as asked, lowered to what this server's limits allow; 1 for studies stored before longer runs"}
            budget:
              type: object
              required: [max_runs, max_particle_steps]
              additionalProperties: false
              properties:
                max_runs: {type: integer}
                max_particle_steps: {type: [number, "null"]}
            method: {type: string, enum: [hinge_J2_window, hinge_J2_corrected], description: "studies stored before the choice say hinge_J2_corrected"}
        progress:
          type: object
          required: [rounds, runs_total, runs_finished, runs_by_state, max_runs, particle_steps, max_particle_steps]
          additionalProperties: false
          properties:
            rounds: {type: integer, minimum: 1, description: "rounds of runs placed so far, the coarse one included"}
            runs_total: {type: integer, minimum: 0}
            runs_finished: {type: integer, minimum: 0}
            runs_by_state:
              type: object
              required: [queued, running, succeeded, failed, cancelled]
              additionalProperties: false
              properties:
                queued: {type: integer, minimum: 0}
                running: {type: integer, minimum: 0}
                succeeded: {type: integer, minimum: 0}
                failed: {type: integer, minimum: 0}
                cancelled: {type: integer, minimum: 0}
            max_runs: {type: integer}
            particle_steps: {type: number, description: "particles x steps of the succeeded runs"}
            max_particle_steps: {type: [number, "null"]}
        gamma_c:
          $ref: "#/components/schemas/OnsetEstimate"
          description: The estimate after the last finished round; null until the coarse round has finished.
        outcome:
          type: [object, "null"]
          description: Why the study stopped; null while it goes on.
          required: [stop, reason, converged]
          additionalProperties: false
          properties:
            stop: {type: string, enum: [tolerance, budget, no_onset, failed]}
            reason: {type: string}
            converged: {type: boolean, description: "stop is tolerance"}
        links:
          type: object
          required: [self]
          additionalProperties: false
          properties:
            self: {type: string}
        points:
          type: array
          description: Every Gamma measured so far, increasing; absent in the list.
          items:
            type: object
            required: [gamma, seeds, J, J_corrected, J2_corrected, jobs]
            additionalProperties: false
            properties:
              gamma: {type: number}
              seeds: {type: array, items: {type: integer}}
              J: {$ref: "#/components/schemas/SeedStats"}
              J_corrected:
                type: object
                required: [mean, stderr, count]
                additionalProperties: false
                properties:
                  mean: {type: number}
                  stderr: {type: number}
                  count: {type: integer, minimum: 0}
              J2_corrected: {$ref: "#/components/schemas/SeedStats"}
              jobs: {type: array, items: {type: string}, description: "the ids of the point's runs, finished or not"}
        history:
          type: array
          description: One entry per finished round, in order; absent in the list.
          items: {$ref: "#/components/schemas/OnsetRound"}

    OnsetRound:
      type: object
      description: What the study decided when a round's runs had all finished.
      required: [round, runs, particle_steps, reason, stop]
      additionalProperties: false
      properties:
        round: {type: integer, minimum: 1}
        runs: {type: integer, description: "runs of the study up to this round"}
        particle_steps: {type: number}
        gamma_c: {$ref: "#/components/schemas/OnsetEstimate"}
        stop: {type: [string, "null"], description: "tolerance, budget, no_onset or failed; null when it placed a next round"}
        reason: {type: string}
        next:
          type: array
          description: The next round's runs (new seeds at a measured Gamma)
          items:
            type: object
            required: [gamma, runs]
            additionalProperties: false
            properties:
              gamma: {type: number}
              runs: {type: integer, minimum: 1}
              length: {type: integer, minimum: 1, description: "each run measures this many times the base's periods_measure (absent in rounds decided before longer runs)"}

    OnsetEstimate:
      type: [object, "null"]
      description: |
        Gamma_c by the study's method (as GammaC) over the points so far;
        `width` = p84 - p16 when found; `bracketed`: measured points lie
        within the tolerance of Gamma_c on both sides, the one above with a
        J2_corrected above 3 standard errors (since 2026-12-21; a point at
        the kink counted before); `stable`: Gamma_c is
        within tolerance / 2 of the previous round's (absent in rounds
        decided before the rule).
      required: [found, method, reason, bracketed]
      additionalProperties: false
      properties:
        found: {type: boolean}
        method: {type: string, enum: [hinge_J2_window, hinge_J2_corrected]}
        reason: {type: string}
        value: {type: number}
        std: {type: number}
        p16: {type: number}
        p84: {type: number}
        width: {type: number}
        J0: {type: number}
        slope: {type: number}
        bracketed: {type: boolean}
        stable: {type: boolean}
        first_significant_gamma: {type: [number, "null"]}
        cutoffs: {type: array, items: {type: number}, description: "hinge_J2_window: the upper cut-offs of the pooled fits"}
        cutoff_gamma_c: {type: array, items: {type: number}, description: "hinge_J2_window: Gamma_c fitted up to each cut-off"}
        chi2: {type: number}
        dof: {type: integer}
        misfit: {type: boolean, description: "no hinge fits (chi2 > dof + 3 sqrt(2 dof)); the band is then onset_bracket, which the study divides"}
        onset_bracket: {type: array, items: {type: number}, description: "when misfit: the bracket's two ends"}

    OnsetList:
      type: object
      required: [onsets, next_page_token]
      additionalProperties: false
      properties:
        onsets:
          type: array
          items: {$ref: "#/components/schemas/Onset"}
        next_page_token: {type: [string, "null"]}

    FieldError:
      type: object
      required: [field, message]
      additionalProperties: false
      properties:
        field:
          type: string
          description: |
            The parameter, query parameter (`state`, `limit`, `page_token`) or
            path parameter (`n`) at fault; empty for the body as a whole.
        message: {type: string}

    Problem:
      type: object
      description: RFC 9457 problem details.
      required: [type, title, status, detail, instance]
      additionalProperties: false
      properties:
        type:
          type: string
          format: uri
          description: "https://grainflow.dev/problems/ and the title as a slug, e.g. validation-failed"
        title: {type: string, description: "the same for every problem of this kind"}
        status: {type: integer, minimum: 400, maximum: 599}
        detail: {type: string, description: "this occurrence, in words a user can act on"}
        instance: {type: string, description: "the request path"}
        errors:
          type: array
          description: For validation problems, every offending field.
          items: {$ref: "#/components/schemas/FieldError"}
        request_id:
          type: string
          description: |
            For a failure of the service (500, and 503 from the database): the
            server's log line with the full error carries the same id.
