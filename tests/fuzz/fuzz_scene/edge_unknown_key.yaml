version: 1
category: mug
camera: {elevation_degrees: 30}
