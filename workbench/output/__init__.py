"""What a reader looks at: the one module that talks to Rerun (``recording``), the paper's
figures as PNGs (``figures``) and the processes that draw them (``figure_worker``), and the
campaign's figures (``campaign_figures``).

May import: every layer below (``study``, ``dynamics``, ``environment``, ``numerics``) and
``workbench.atomic``. Only the top-level modules (``cli``, ``campaign_cli``, ``warmup``) import it.
"""
