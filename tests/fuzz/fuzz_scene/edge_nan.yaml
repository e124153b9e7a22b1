version: 1
category: book
camera: {elevation_deg: .nan, azimuth_deg: [.inf, 1]}
