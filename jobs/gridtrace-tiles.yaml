# Renders one frame as tiles on an Open Job Description scheduler (AWS
# Deadline Cloud, or `openjd run` on one machine), then merges them: a step
# of Tiles tasks, one per tile, and a Merge step that waits for all of
# them. Every tile is the whole render's pixels bit for bit, so the merged
# frame is the whole render.
#
#   openjd run jobs/gridtrace-tiles.yaml --step Merge --run-dependencies \
#       -p Scene=$PWD/scene.txt -p Output=$PWD/frame.png -p Tiles=4 \
#       -p Width=800 -p Height=600 -p Flags="-jittered_samples 16"
specificationVersion: 'jobtemplate-2023-09'
name: gridtrace tiles
parameterDefinitions:
  - name: Scene
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: The scene file (meshes are read from beside it).
  - name: Output
    type: PATH
    objectType: FILE
    dataFlow: OUT
    description: The merged frame (.png, .tga or .ppm); tiles go beside it.
  - name: Tiles
    type: INT
    minValue: 1
    maxValue: 4096
    default: 4
  - name: Width
    type: INT
    minValue: 1
    default: 512
  - name: Height
    type: INT
    minValue: 1
    default: 512
  - name: Flags
    type: STRING
    default: ""
    description: Render flags for every tile (samplers, filter, -accel, -bounces, ...).
  - name: Gridtrace
    type: STRING
    default: gridtrace
    description: The gridtrace program, a path or a name on PATH.
steps:
  - name: Tiles
    parameterSpace:
      taskParameterDefinitions:
        - name: Tile
          type: INT
          range: "1-{{Param.Tiles}}"
    script:
      actions:
        onRun:
          command: bash
          args:
            - -c
            - >-
              exec "$0" -input "$1" -size {{Param.Width}} {{Param.Height}} $2
              -tile $(({{Task.Param.Tile}} - 1))/{{Param.Tiles}}
              -output "$3.tile$(({{Task.Param.Tile}} - 1)).png" -quiet
            - "{{Param.Gridtrace}}"
            - "{{Param.Scene}}"
            - "{{Param.Flags}}"
            - "{{Param.Output}}"
  - name: Merge
    dependencies:
      - dependsOn: Tiles
    script:
      actions:
        onRun:
          command: bash
          args:
            - -c
            - >-
              tiles=(); for ((i = 0; i < $2; i++)); do tiles+=("$1.tile$i.png"); done;
              exec "$0" merge -output "$1" "${tiles[@]}"
            - "{{Param.Gridtrace}}"
            - "{{Param.Output}}"
            - "{{Param.Tiles}}"
