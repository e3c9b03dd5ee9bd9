id: rigid-sliding
