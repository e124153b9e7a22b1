version: 1
category: cup
