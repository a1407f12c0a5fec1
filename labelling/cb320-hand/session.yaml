format: cadon-label.session/2
dataset:
  path: ../../data/cb320
  generator: {preset: cans-books, seed: 0, width: 320, height: 240}
  fingerprint: sha256:9bf7adc59ce7121ef04598deee396901218626e4898ec0bbe02903b873b752f8
schema: ../schemas/shipped.yaml
