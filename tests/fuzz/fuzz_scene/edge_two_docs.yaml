version: 1
category: [mug
---
version: 2
