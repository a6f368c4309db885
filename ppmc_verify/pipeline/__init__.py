"""The pipeline: stages run in order (certify orchestration; the stage runner)."""
