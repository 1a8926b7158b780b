"""The rendered book in a real browser (``make browser``); see conftest.py."""
