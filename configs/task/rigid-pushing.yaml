id: rigid-pushing
options: {}
