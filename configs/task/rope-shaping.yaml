id: rope-shaping
options: {}
