id: rope-shaping
