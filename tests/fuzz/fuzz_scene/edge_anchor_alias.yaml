version: 1
category: chair
lights: &l {count: [1, 2]}
environment: *l
