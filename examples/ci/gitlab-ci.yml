# GitLab CI: the verification suite in 4 parallel jobs, each with its JUnit report as an
# artifact (GitLab shows the cases in the merge request's test report), then a merge job.
# Copy into .gitlab-ci.yml. GitLab numbers parallel jobs CI_NODE_INDEX = 1..CI_NODE_TOTAL.
stages: [verify, report]

variables:
  CARGO_HOME: $CI_PROJECT_DIR/.cargo

.trussclimb: &trussclimb
  image: rust:1
  before_script:
    - cargo install --locked --git https://gitlab.com/OWNER/trussclimb trussclimb
  cache:
    key: cargo
    paths: [.cargo/]

verify:
  <<: *trussclimb
  stage: verify
  parallel: 4
  script:
    - export TRUSSCLIMB_SHARD="$((CI_NODE_INDEX - 1))/$CI_NODE_TOTAL"
    - trussclimb verify trusses/ --seeds 1..20
        --jsonl shard-$CI_NODE_INDEX.jsonl --junit shard-$CI_NODE_INDEX.xml
        --record-dir recordings
  artifacts:
    when: always
    paths: [shard-*.jsonl, recordings/]
    reports:
      junit: shard-$CI_NODE_INDEX.xml

merge:
  <<: *trussclimb
  stage: report
  when: always
  needs:
    - job: verify
      artifacts: true
  script:
    - trussclimb report merge shard-*.jsonl --junit trussclimb.xml
  artifacts:
    when: always
    reports:
      junit: trussclimb.xml
