id: rigid-pushing
