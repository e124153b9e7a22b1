version: 1
category: mug
image: {width: 100000, height: 100000}
