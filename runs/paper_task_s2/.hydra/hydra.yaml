hydra:
  run:
    dir: /work/main/runs/paper_task_s2
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${experiment_name}_${action.name}_s${seed}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: tsloco.train
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: "python -m tsloco.train [KEY=VALUE ...]: train a PPO policy (rsl-rl)\
      \ for Cassie with task-space\nor joint-space residual actions (Duan et al.,\
      \ ICRA 2021). Writes a run directory,\noutputs/runs/<date>_<action>_s<seed>/:\
      \ checkpoints/, metrics.csv, train.rrd, manifest.json,\n.hydra/config.yaml.\
      \ The configuration is checked before anything is written.\n\nConfig groups\
      \ (GROUP=CHOICE; +experiment=NAME adds a named recipe):\n$APP_CONFIG_GROUPS\n\
      Common keys:\n  action=task|joint|task_ik     action space (task: foot setpoints\
      \ + inverse dynamics)\n  seed=0                        one seed; seed=0..4 runs\
      \ seeds 0-4 as a multirun\n  train.iterations=3            PPO iterations (5000\
      \ samples each; 1600 = 8 M samples)\n  train.save_interval=50        a checkpoint\
      \ every this many iterations\n  env.workers=null              threads stepping\
      \ the simulations (null = all cores)\n  env.num_envs=32               parallel\
      \ simulations\n  resume=RUN                    continue RUN (a run directory\
      \ or .pt) for train.iterations more\n  hydra/launcher=local|slurm    where a\
      \ multirun's jobs run (joblib here, SLURM on a cluster)\n\nExamples:\n  python\
      \ -m tsloco.train +experiment=walk action=task seed=0..4\n  python -m tsloco.train\
      \ resume=runs/task_fast_step_s0 train.iterations=100\n\n--cfg job prints the\
      \ composed configuration; --hydra-help lists Hydra's own flags.\n"
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: RUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.run.dir=/work/main/runs/paper_task_s2
    - hydra.mode=RUN
    task:
    - +experiment=paper
    - action=task
    - seed=2
    - env.workers=1
    - train.iterations=1593
  job:
    name: train
    chdir: false
    override_dirname: +experiment=paper,action=task,env.workers=1,seed=2,train.iterations=1593
    id: ???
    num: ???
    config_name: train
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/train_tree/tsloco/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: /work/main/runs/paper_task_s2
    choices:
      experiment: paper
      randomize: none
      sim: floor
      sim/actuator: paper
      ppo: paper
      reference: default
      reward: paper
      gains: paper
      action: task
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
