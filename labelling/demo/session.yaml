{dataset: /tmp/demo, schema: /work/main/labelling/schemas/shipped.yaml}
