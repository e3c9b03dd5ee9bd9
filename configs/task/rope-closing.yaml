id: rope-closing
options: {}
