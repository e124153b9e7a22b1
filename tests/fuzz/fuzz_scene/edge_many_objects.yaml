version: 1
category: mug
targets: {count: 100000}
distractors: {count: [0, 100000]}
