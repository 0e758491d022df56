"""The compiled plan_path client (plan_path_client.c) and its Python driver (compiled_client.py)."""
