id: rigid-insertion-two-agents
