id: rigid-sliding
options: {}
