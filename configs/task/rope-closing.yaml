id: rope-closing
