id: rigid-insertion-two-agents
options: {}
