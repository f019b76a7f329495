# hadolint settings for the Dockerfile (tests/test_docker.py); kept in the repo so a user's own config
# cannot loosen them. Every finding, down to "info", fails the lint.
failure-threshold: info
trustedRegistries:
  - docker.io
