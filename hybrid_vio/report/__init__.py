"""The survey report (``hvio survey``): typed section results (results.py), one function per
section (sections.py), the page writers (blocks.py, render.py) and the stages (survey.py)."""
