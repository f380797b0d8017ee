"""navlab's navigation engine: pure Python + numpy; never imports viser or app."""
