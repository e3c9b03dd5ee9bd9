name: transformer
options:
  hidden: 64
