id: rigid-insertion
