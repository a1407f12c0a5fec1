format: cadon-label.session/2
dataset:
  path: ../../data/demo
  generator: {preset: demo, seed: 0, width: 160, height: 120}
  fingerprint: sha256:216995751aed212dab8d96ec60e05d6bedb91254686602efd3c7239dcf8303c1
schema: ../schemas/shipped.yaml
