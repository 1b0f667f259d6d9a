"""Hitting policies that need no learning, on the environments' public API (layered pingpong_env <- policies <-
agents): the scripted controller (:mod:`policies.scripted`), the search for the balls any policy could return
(:mod:`policies.returnable`) and the subcommands that run a policy (:mod:`policies.commands`: ``render``,
``returnable``; :mod:`policies.bench`: the scripted controller's figures of ``pingpong bench``)."""
