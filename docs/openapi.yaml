openapi: 3.0.3
info:
  title: Haze render service
  version: 0.1.0
  description: >
    Upload an OpenVDB volume once, then render it with any camera, lights and quality.
    Errors are JSON: {"error": {"code", "message", "field"}}. With HAZE_TOKEN set, every
    route but /healthz and the web page (/ and /web/) needs "Authorization: Bearer <token>".
servers:
  - url: http://127.0.0.1:8080
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message, field]
          properties:
            code: {type: string, example: invalid_scene}
            message: {type: string, example: "must be in (0, 180)"}
            field: {type: string, nullable: true, example: camera.fov_y_deg}
    Volume:
      type: object
      properties:
        id: {type: string, description: sha256 of the uploaded bytes, pattern: "^[0-9a-f]{64}$"}
        bytes: {type: integer}
        grid: {type: string, description: the grid a render uses by default}
        grids:
          type: array
          items:
            type: object
            properties:
              name: {type: string}
              type: {type: string}
              class: {type: string}
              active_voxels: {type: integer}
        emission_grids: {type: array, items: {type: string}, description: "the scalar fog grids that emission.grid may name"}
        world_bounds:
          type: object
          nullable: true
          properties:
            min: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
            max: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
        dims: {type: array, items: {type: integer}, description: dense voxel block, padding included}
        active_voxels: {type: integer}
        warnings: {type: array, items: {type: string}}
    Scene:
      type: object
      description: The scene JSON of docs/SCENE.md; "volume" is a stored volume's id.
      required: [volume]
      properties:
        volume: {type: string}
  responses:
    Error:
      description: A refused request
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Image:
      description: The rendered image
      headers:
        Server-Timing: {schema: {type: string}, description: "each pass that ran with its milliseconds, e.g. light_map_0;dur=12.5, camera;dur=40.1"}
        X-Haze-AFM-Cache: {schema: {type: string, enum: [hit, miss, none]}, description: "none: the render needed no map (dual, or no lights)"}
        X-Haze-Level: {schema: {type: integer, minimum: 0}, description: "the level of detail the camera pass marched (0: the file's voxels)"}
      content:
        image/png: {schema: {type: string, format: binary}}
        image/x-exr: {schema: {type: string, format: binary}}
security:
  - bearer: []
paths:
  /:
    get:
      summary: The web preview page (HTML; docs/API.md "Web page")
      security: []
      responses:
        "200": {description: The page, content: {text/html: {schema: {type: string}}}}
  /web/{name}:
    parameters:
      - {name: name, in: path, required: true, schema: {type: string}, example: app.js}
    get:
      summary: The page's scripts and style sheet (embedded in the server at build time)
      security: []
      responses:
        "200":
          description: The file
          content:
            text/javascript: {schema: {type: string}}
            text/css: {schema: {type: string}}
        "404": {$ref: "#/components/responses/Error"}
  /healthz:
    get:
      summary: Liveness and renderer identity
      security: []
      responses:
        "200":
          description: The GL renderer and EGL platform in use
          content:
            application/json:
              schema:
                type: object
                properties:
                  status: {type: string}
                  egl_platform: {type: string, enum: [device, surfaceless]}
                  gl:
                    type: object
                    properties:
                      vendor: {type: string}
                      renderer: {type: string}
                      version: {type: string}
  /v1/volumes:
    post:
      summary: Store a volume (the raw .vdb bytes, Content-Type application/octet-stream)
      requestBody:
        required: true
        content:
          application/octet-stream: {schema: {type: string, format: binary}}
      responses:
        "201": {description: Stored, content: {application/json: {schema: {$ref: "#/components/schemas/Volume"}}}}
        "200": {description: The same bytes were already stored, content: {application/json: {schema: {$ref: "#/components/schemas/Volume"}}}}
        "400": {$ref: "#/components/responses/Error"}
        "401": {$ref: "#/components/responses/Error"}
        "413": {$ref: "#/components/responses/Error"}
        "415": {$ref: "#/components/responses/Error"}
    get:
      summary: List stored volumes
      responses:
        "200":
          description: Every stored volume
          content:
            application/json:
              schema:
                type: object
                properties:
                  volumes: {type: array, items: {$ref: "#/components/schemas/Volume"}}
        "401": {$ref: "#/components/responses/Error"}
  /v1/volumes/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string, pattern: "^[0-9a-f]{64}$"}}
    get:
      summary: Describe a volume
      responses:
        "200": {description: The volume, content: {application/json: {schema: {$ref: "#/components/schemas/Volume"}}}}
        "400": {$ref: "#/components/responses/Error"}
        "401": {$ref: "#/components/responses/Error"}
        "404": {$ref: "#/components/responses/Error"}
    delete:
      summary: Delete a volume
      responses:
        "200": {description: Deleted, content: {application/json: {schema: {type: object, properties: {deleted: {type: string}}}}}}
        "400": {$ref: "#/components/responses/Error"}
        "401": {$ref: "#/components/responses/Error"}
        "404": {$ref: "#/components/responses/Error"}
  /v1/render:
    post:
      summary: Render a scene whose "volume" is a stored id
      requestBody:
        required: true
        content:
          application/json: {schema: {$ref: "#/components/schemas/Scene"}}
      responses:
        "200": {$ref: "#/components/responses/Image"}
        "400": {$ref: "#/components/responses/Error"}
        "401": {$ref: "#/components/responses/Error"}
        "404": {$ref: "#/components/responses/Error"}
        "413": {$ref: "#/components/responses/Error"}
        "503": {$ref: "#/components/responses/Error"}
  /v1/volumes/{id}/render:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string, pattern: "^[0-9a-f]{64}$"}}
    post:
      summary: The same as /v1/render with the id in the path ("volume" may be left out; if given it must match)
      requestBody:
        required: true
        content:
          application/json: {schema: {$ref: "#/components/schemas/Scene"}}
      responses:
        "200": {$ref: "#/components/responses/Image"}
        "400": {$ref: "#/components/responses/Error"}
        "401": {$ref: "#/components/responses/Error"}
        "404": {$ref: "#/components/responses/Error"}
        "413": {$ref: "#/components/responses/Error"}
        "503": {$ref: "#/components/responses/Error"}
  /metrics:
    get:
      summary: Prometheus metrics
      responses:
        "200": {description: Prometheus text format 0.0.4, content: {text/plain: {schema: {type: string}}}}
        "401": {$ref: "#/components/responses/Error"}
