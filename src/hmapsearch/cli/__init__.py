"""The command line: the parser and the commands (``main``), shared argument types
(``args``), the result-reading commands (``results``) and the key reference (``keyref``).

``python -m hmapsearch.cli`` runs it as the ``hmapsearch`` script does."""
