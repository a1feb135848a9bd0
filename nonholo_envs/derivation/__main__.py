"""``python -m nonholo_envs.derivation``: regenerate the shipped equations of motion."""

from nonholo_envs.derivation.codegen import write_generated

if __name__ == "__main__":
    for path in write_generated():
        print(f"wrote {path}")
