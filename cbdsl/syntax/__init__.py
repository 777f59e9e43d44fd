"""The cbdsl language: grammar, typed tree, parser, formatter and checker.

Policies are written in the control basis notation of the thesis, in Unicode or
an ASCII spelling that gives the same tree::

    robot pioneer2_edubot
    world experiment1
    main = M^<Base,Manip>φ ◁ H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)

The API, light to import (lark and pydantic only):

* :func:`parse_policy` / :func:`parse_expression`: text → tree, raising
  :class:`~cbdsl.errors.CbdslSyntaxError` with every statement that does not parse;
* :func:`format_policy` / :func:`format_expression`: tree → canonical text;
* :func:`check_policy` / :func:`check_expression`: tree → diagnostics (errors
  and warnings), extensible with passes;
* :func:`expand`: the main composition with its definitions inlined;
* :func:`same_shape` / :func:`shape`: compare trees while ignoring spans;
* :func:`register_controller` / :func:`register_symbol`: the known names (a
  controller type is a :class:`cbdsl.binding.ControllerType`).

See ``docs/language.md`` for the notation and the grammar.
"""

from cbdsl.syntax.ast import (
    AnnotatedStep,
    Call,
    Comment,
    Concurrent,
    Controller,
    Definition,
    Expr,
    Keyword,
    MainDecl,
    Name,
    Node,
    Number,
    OptionDecl,
    Policy,
    RobotDecl,
    SeqLink,
    SeqOp,
    Sequence,
    Signature,
    Statement,
    StepSetting,
    String,
    SubjectTo,
    Symbol,
    Value,
    WorldDecl,
    iter_expressions,
    same_shape,
    shape,
)
from cbdsl.syntax.checker import (
    DEFAULT_PASSES,
    CheckPass,
    check_expression,
    check_policy,
    errors_only,
    raise_for_errors,
    step_settings,
)
from cbdsl.syntax.expand import expand, expand_expression
from cbdsl.syntax.formatter import format_expression, format_policy
from cbdsl.syntax.outline import outline_expression, outline_policy
from cbdsl.syntax.parser import parse_expression, parse_policy
from cbdsl.syntax.registry import (
    ControllerSignature,
    SymbolInfo,
    controller_type,
    controller_type_names,
    register_controller,
    register_symbol,
    symbol_names,
)

__all__ = [
    "AnnotatedStep",
    "Call",
    "CheckPass",
    "Comment",
    "Concurrent",
    "Controller",
    "ControllerSignature",
    "DEFAULT_PASSES",
    "Definition",
    "Expr",
    "Keyword",
    "MainDecl",
    "Name",
    "Node",
    "Number",
    "OptionDecl",
    "Policy",
    "RobotDecl",
    "SeqLink",
    "SeqOp",
    "Sequence",
    "Signature",
    "Statement",
    "StepSetting",
    "String",
    "SubjectTo",
    "Symbol",
    "SymbolInfo",
    "Value",
    "WorldDecl",
    "check_expression",
    "check_policy",
    "controller_type",
    "controller_type_names",
    "errors_only",
    "expand",
    "expand_expression",
    "format_expression",
    "format_policy",
    "iter_expressions",
    "outline_expression",
    "outline_policy",
    "parse_expression",
    "parse_policy",
    "raise_for_errors",
    "register_controller",
    "register_symbol",
    "same_shape",
    "shape",
    "step_settings",
    "symbol_names",
]
