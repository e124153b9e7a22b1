version: 1
category: mug
image: {width: 64
