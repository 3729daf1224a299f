"""Running an experiment: ``plan.resolve`` checks a request and builds everything it needs without
writing; ``execute.execute`` is the only step that writes the run folder, trains (trainer.py,
across processes with distributed.py) and scores it. Above data, models, config, storage, eval,
explain and deploy; below study."""
