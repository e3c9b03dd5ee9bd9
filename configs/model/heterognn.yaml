name: heterognn
options:
  hidden: 64
