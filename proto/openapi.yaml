openapi: 3.1.0
info:
  title: peridynd
  version: 0.1.0
  description: |
    The peridyn lab service: submit peridynamics cases, follow their progress live,
    fetch their results. Every route under /api/v1 except /api/v1/health wants
    `Authorization: Bearer <token>` (create one with `peridynd token add NAME`).
    Event-stream routes also take `?access_token=` because browsers' EventSource
    cannot set headers. Errors are `application/problem+json` (see Problem); the
    `path` of each entry in `errors` is a JSON Pointer into the case document for
    case validation errors, or the name of the offending field, header or parameter.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
paths:
  /api/v1/health:
    get:
      summary: Liveness and queue size; no token needed.
      security: []
      responses:
        "200":
          description: The server is up.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
  /metrics:
    get:
      summary: Prometheus text (queue depth, running jobs, steps/s, request counts and latencies).
      description: Open to loopback peers; others need an admin token.
      security: []
      responses:
        "200":
          description: Metrics in the Prometheus text format 0.0.4.
          content:
            text/plain: {schema: {type: string}}
        "403": {$ref: "#/components/responses/Problem"}
  /api/v1/me:
    get:
      summary: The caller's user name and admin flag.
      responses:
        "200":
          description: Who the token belongs to.
          content:
            application/json:
              schema:
                type: object
                properties:
                  name: {type: string}
                  admin: {type: boolean}
        "401": {$ref: "#/components/responses/Problem"}
  /api/v1/cases:
    post:
      summary: Store a case after the core has validated it.
      requestBody:
        required: true
        description: The case document itself, or `{"case": CASE}`.
        content:
          application/json:
            schema: {$ref: "schemas/case.schema.json"}
      responses:
        "201":
          description: Stored. Location names the new case.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CaseRecord"}
        "400": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
    get:
      summary: List cases, newest first.
      parameters:
        - {$ref: "#/components/parameters/limit"}
        - {$ref: "#/components/parameters/cursor"}
        - {name: owner, in: query, schema: {type: string}, description: Only this user's cases.}
      responses:
        "200":
          description: One page.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CasePage"}
  /api/v1/cases/{id}:
    parameters:
      - {$ref: "#/components/parameters/id"}
    get:
      summary: A stored case with its document.
      responses:
        "200":
          description: The case.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CaseRecord"}
        "404": {$ref: "#/components/responses/Problem"}
    delete:
      summary: Delete a case (its owner or an admin). Jobs keep their own copy of the document.
      responses:
        "204": {description: Deleted.}
        "403": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs:
    post:
      summary: Submit a job, by inline case or by stored case id.
      parameters:
        - name: Idempotency-Key
          in: header
          schema: {type: string, minLength: 1, maxLength: 200}
          description: |
            A retry with the same key and body answers the job created first (header
            `Idempotent-Replayed: true`); the same key with another body is a 422.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              oneOf:
                - type: object
                  additionalProperties: false
                  required: [case]
                  properties:
                    case: {$ref: "schemas/case.schema.json"}
                - type: object
                  additionalProperties: false
                  required: [case_id]
                  properties:
                    case_id: {type: integer}
      responses:
        "202":
          description: Queued. Location names the job.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "400": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
        "429": {$ref: "#/components/responses/Problem"}
    get:
      summary: List jobs, newest first.
      parameters:
        - {$ref: "#/components/parameters/limit"}
        - {$ref: "#/components/parameters/cursor"}
        - {name: state, in: query, schema: {$ref: "#/components/schemas/JobState"}}
        - {name: owner, in: query, schema: {type: string}, description: A user name, or `me`.}
      responses:
        "200":
          description: One page.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/JobPage"}
        "400": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}:
    parameters:
      - {$ref: "#/components/parameters/id"}
    get:
      summary: A job's state, latest progress and, once finished, its summary.
      responses:
        "200":
          description: The job.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "404": {$ref: "#/components/responses/Problem"}
    delete:
      summary: Delete a job that is not running, with its results (its owner or an admin).
      responses:
        "204": {description: Deleted.}
        "403": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/case:
    parameters:
      - {$ref: "#/components/parameters/id"}
    get:
      summary: The case document the job runs.
      responses:
        "200":
          description: The document as submitted.
          content:
            application/json:
              schema: {$ref: "schemas/case.schema.json"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/cancel:
    parameters:
      - {$ref: "#/components/parameters/id"}
    post:
      summary: Cancel a job (its owner or an admin).
      responses:
        "200":
          description: A queued job is cancelled at once; a cancelled one stays so.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "202":
          description: The running solver stops at its next poll; follow the events for `cancelled`.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "403": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/rerun:
    parameters:
      - {$ref: "#/components/parameters/id"}
    post:
      summary: Queue a new job with the same case, owned by the caller.
      responses:
        "202":
          description: The new job (`rerun_of` names the old one).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "404": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
        "429": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/events:
    parameters:
      - {$ref: "#/components/parameters/id"}
      - {$ref: "#/components/parameters/access_token"}
      - {$ref: "#/components/parameters/last_event_id_query"}
      - {$ref: "#/components/parameters/Last-Event-ID"}
    get:
      summary: The job's events as Server-Sent Events, replayed from Last-Event-ID then live.
      description: |
        Events: `state` (JobStateEvent), `progress` (Progress), `curve` ({"points": [CurvePoint]}),
        `snapshot` ({"index","step","time_s","stage_index"}), `message` ({"message"}), and
        `deleted` (no id) when the job is deleted while followed. Each stored event has an
        `id`, increasing by one per job, kept across restarts. A comment line `: heartbeat` is sent
        while quiet. After the final state the server sends `end` and closes; `end` is also sent when
        the server shuts down.
      security: [{bearer: []}, {query_token: []}]
      responses:
        "200":
          description: The stream.
          content:
            text/event-stream: {schema: {type: string}}
        "401": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/events:
    parameters:
      - {$ref: "#/components/parameters/access_token"}
      - {$ref: "#/components/parameters/last_event_id_query"}
      - {$ref: "#/components/parameters/Last-Event-ID"}
    get:
      summary: Every job's state changes (stored, with ids) and progress (live only, no id) as SSE.
      description: Events `state` (JobStateEvent), `deleted` ({"id","state":"deleted"}), `progress` ({"id","fraction","step","broken_bonds"}).
      security: [{bearer: []}, {query_token: []}]
      responses:
        "200":
          description: The stream.
          content:
            text/event-stream: {schema: {type: string}}
        "401": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/curve:
    parameters:
      - {$ref: "#/components/parameters/id"}
      - name: format
        in: query
        schema: {enum: [json, csv]}
        description: Default json; `Accept: text/csv` also selects CSV.
    get:
      summary: Force-displacement series of every observable, so far or final.
      responses:
        "200":
          description: JSON, or CSV with header `step,time_s,stage,broken_bonds,<obs>_displacement_m,<obs>_force_N,...`.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Curve"}
            text/csv: {schema: {type: string}}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/summary:
    parameters:
      - {$ref: "#/components/parameters/id"}
    get:
      summary: The core's RunSummary of a finished job (max force, displacement at max, timings).
      responses:
        "200":
          description: The summary.
          content:
            application/json: {schema: {type: object}}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/snapshots:
    parameters:
      - {$ref: "#/components/parameters/id"}
    get:
      summary: The job's damage snapshots (the last one is the final state).
      responses:
        "200":
          description: The list.
          content:
            application/json:
              schema:
                type: object
                properties:
                  job_id: {type: integer}
                  items: {type: array, items: {$ref: "#/components/schemas/SnapshotInfo"}}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/snapshots/{index}:
    parameters:
      - {$ref: "#/components/parameters/id"}
      - {$ref: "#/components/parameters/index"}
      - name: format
        in: query
        schema: {enum: [binary, json]}
        description: Default binary; `Accept: application/json` also selects JSON.
    get:
      summary: One snapshot, as the compact binary blob or as JSON.
      description: |
        Binary (little-endian): "PDSNAP01", u64 particles, i64 step, f64 time_s, i32 stage_index,
        u32 0, f32 damage[particles], f32 displacement[3*particles] (x y z interleaved, m).
      responses:
        "200":
          description: The snapshot.
          content:
            application/octet-stream: {schema: {type: string, format: binary}}
            application/json:
              schema:
                type: object
                properties:
                  job_id: {type: integer}
                  index: {type: integer}
                  step: {type: integer}
                  time_s: {type: number}
                  stage_index: {type: integer}
                  particles: {type: integer}
                  damage: {type: array, items: {type: number}}
                  displacement: {type: array, items: {type: number}}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/snapshots/{index}/vtu:
    parameters:
      - {$ref: "#/components/parameters/id"}
      - {$ref: "#/components/parameters/index"}
    get:
      summary: One snapshot as a ParaView-readable VTU file (reference positions, damage, displacement).
      responses:
        "200":
          description: VTK XML UnstructuredGrid.
          content:
            application/xml: {schema: {type: string}}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/jobs/{id}/vtu:
    parameters:
      - {$ref: "#/components/parameters/id"}
    get:
      summary: The latest snapshot (the final state of a finished job) as VTU.
      responses:
        "200":
          description: VTK XML UnstructuredGrid.
          content:
            application/xml: {schema: {type: string}}
        "404": {$ref: "#/components/responses/Problem"}
components:
  securitySchemes:
    bearer: {type: http, scheme: bearer}
    query_token: {type: apiKey, in: query, name: access_token}
  parameters:
    id: {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    index:
      name: index
      in: path
      required: true
      schema: {oneOf: [{type: integer, minimum: 0}, {const: latest}]}
    limit: {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 200, default: 50}}
    cursor: {name: cursor, in: query, schema: {type: string}, description: next_cursor of the previous page.}
    access_token: {name: access_token, in: query, schema: {type: string}, description: The bearer token, for EventSource.}
    last_event_id_query: {name: last_event_id, in: query, schema: {type: integer, minimum: 0}}
    Last-Event-ID: {name: Last-Event-ID, in: header, schema: {type: integer, minimum: 0}}
  responses:
    Problem:
      description: What went wrong, and where.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
  schemas:
    Problem:
      type: object
      required: [type, title, status, detail, errors]
      properties:
        type: {type: string}
        title: {type: string}
        status: {type: integer}
        detail: {type: string}
        errors:
          type: array
          items:
            type: object
            required: [path, message]
            properties:
              path: {type: string}
              message: {type: string}
    Health:
      type: object
      properties:
        status: {enum: [ok, stopping]}
        version: {type: string}
        schema_version: {type: integer}
        queued: {type: integer}
        running: {type: integer}
        workers: {type: integer}
    JobState: {enum: [queued, running, succeeded, failed, cancelled]}
    Progress:
      type: object
      properties:
        step: {type: integer}
        stage_index: {type: integer}
        stage: {type: string}
        stage_count: {type: integer}
        fraction: {type: number, minimum: 0, maximum: 1}
        elapsed_s: {type: number}
        eta_s: {type: [number, "null"]}
        force_N: {type: number}
        displacement_m: {type: number}
        broken_bonds: {type: integer}
        steps_per_s: {type: number}
        load_increment: {type: integer}
        iterations_in_increment: {type: integer}
    Job:
      type: object
      required: [id, state, owner, case_name, attempt, created_at]
      properties:
        id: {type: integer}
        state: {$ref: "#/components/schemas/JobState"}
        owner: {type: string}
        case_id: {type: [integer, "null"]}
        case_name: {type: string}
        particles: {type: integer}
        attempt: {type: integer, description: Times a worker has started it (a restart after a crash counts).}
        cancel_requested: {type: boolean}
        rerun_of: {type: [integer, "null"]}
        created_at: {type: string, format: date-time}
        started_at: {type: [string, "null"], format: date-time}
        finished_at: {type: [string, "null"], format: date-time}
        progress: {oneOf: [{$ref: "#/components/schemas/Progress"}, {type: "null"}]}
        summary: {type: [object, "null"]}
        error: {type: [string, "null"]}
        last_event_id: {type: integer}
        threads: {type: [integer, "null"], description: Solver threads, fixed when the job first starts so that a resumed run computes exactly what an uninterrupted one would.}
        checkpoint_step: {type: [integer, "null"], description: Step of the job's stored checkpoint (taken every --checkpoint-interval seconds while it runs; dropped when it finishes).}
        checkpoint_at: {type: [string, "null"], format: date-time}
        resumed_from_step: {type: [integer, "null"], description: This attempt continued from the checkpoint at this step after a restart; null when it ran from the start.}
        links: {type: object, additionalProperties: {type: string}}
    JobStateEvent:
      type: object
      properties:
        id: {type: integer}
        state: {$ref: "#/components/schemas/JobState"}
        attempt: {type: integer}
        owner: {type: string}
        case_name: {type: string}
        at: {type: string, format: date-time}
        reason: {type: string}
        error: {type: string}
        cancel_requested: {type: boolean}
    JobPage:
      type: object
      properties:
        items: {type: array, items: {$ref: "#/components/schemas/Job"}}
        next_cursor: {type: [string, "null"]}
    CaseRecord:
      type: object
      properties:
        id: {type: integer}
        name: {type: string}
        owner: {type: string}
        particles: {type: integer}
        bonds: {type: integer}
        created_at: {type: string, format: date-time}
        case: {$ref: "schemas/case.schema.json"}
    CasePage:
      type: object
      properties:
        items: {type: array, items: {$ref: "#/components/schemas/CaseRecord"}}
        next_cursor: {type: [string, "null"]}
    CurvePoint:
      type: object
      properties:
        index: {type: integer}
        step: {type: integer}
        time_s: {type: number}
        stage_index: {type: integer}
        broken_bonds: {type: integer}
        displacement_m: {type: array, items: {type: number}, description: One per observable.}
        force_N: {type: array, items: {type: number}, description: One per observable.}
    Curve:
      type: object
      properties:
        job_id: {type: integer}
        state: {$ref: "#/components/schemas/JobState"}
        observables: {type: array, items: {type: string}}
        points: {type: array, items: {$ref: "#/components/schemas/CurvePoint"}}
    SnapshotInfo:
      type: object
      properties:
        index: {type: integer}
        step: {type: integer}
        time_s: {type: number}
        stage_index: {type: integer}
        particles: {type: integer}
        bytes: {type: integer}
        href: {type: string}
        vtu: {type: string}
