id: rigid-insertion
options: {}
