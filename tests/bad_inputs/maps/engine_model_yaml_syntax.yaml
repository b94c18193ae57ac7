kind: engine_model
name: x
  geometry: [1, 2
